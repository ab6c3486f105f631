"""The policy a run evaluates and exports, as a running average of its actor's weights (``export_ema_tau``)."""

import copy

from worker.learn.nets import SquashedGaussianActor, polyak


class ExportedAverage:
    """Mixin for agents with an ``actor``: a Polyak average of it that is evaluated and exported (D14)."""

    actor: SquashedGaussianActor

    def init_average(self, tau: float) -> None:
        """Keep an average with Polyak fraction ``tau`` per actor update (0 = export the actor itself)."""
        self.export_tau = tau
        self.averaged = copy.deepcopy(self.actor).requires_grad_(False) if tau else None

    def start_average(self) -> None:
        """Restart the average at the actor as it is now (after BC)."""
        if self.averaged is not None:
            self.averaged.load_state_dict(self.actor.state_dict())

    def update_average(self) -> None:
        """Move the average toward the actor after one actor update."""
        if self.averaged is not None:
            polyak(self.averaged, self.actor, self.export_tau)

    @property
    def exported_actor(self) -> SquashedGaussianActor:
        """The actor that is evaluated and exported: the weight average when ``export_ema_tau`` > 0."""
        return self.averaged if self.averaged is not None else self.actor
