"""Errors that carry a one-line, user-facing explanation (the CLI prints them without a traceback)."""

from __future__ import annotations


class ConfigError(Exception):
    """A setting is wrong or a service it names cannot be reached; the message says what to do."""

    def __init__(self, setting: str, problem: str, hint: str) -> None:
        self.setting = setting
        self.problem = problem
        self.hint = hint
        super().__init__(f"DEXLAB_{setting.upper()}: {problem}. {hint}")
