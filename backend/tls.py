"""TLS for the API (https) and the gateway (wss) from DEXLAB_TLS_CERT / DEXLAB_TLS_KEY: WebXR needs a secure context."""

from __future__ import annotations

import ssl

from backend.config import Settings
from backend.errors import ConfigError


def tls_files(settings: Settings) -> tuple[str, str] | None:
    """(cert, key) paths when TLS is configured, None when neither is set.

    Raises:
        ConfigError: only one of the two is set, or a file cannot be read.
    """
    cert, key = settings.tls_cert, settings.tls_key
    if cert is None and key is None:
        return None
    if cert is None or key is None:
        missing = "tls_cert" if cert is None else "tls_key"
        raise ConfigError(missing, "TLS needs both a certificate and its key",
                          "Set DEXLAB_TLS_CERT and DEXLAB_TLS_KEY together, or neither.")
    for name, path in (("tls_cert", cert), ("tls_key", key)):
        if not path.is_file():
            raise ConfigError(name, f"{path} is not a readable file", "Point it at a PEM file.")
    return str(cert), str(key)


def server_context(settings: Settings) -> ssl.SSLContext | None:
    """A server SSL context for the configured certificate, or None without TLS.

    Raises:
        ConfigError: as `tls_files`, or the certificate and key do not load (not PEM, or not a pair).
    """
    files = tls_files(settings)
    if files is None:
        return None
    context = ssl.SSLContext(ssl.PROTOCOL_TLS_SERVER)
    try:
        context.load_cert_chain(*files)
    except (ssl.SSLError, OSError) as exc:
        raise ConfigError("tls_cert", f"the certificate and key do not load ({exc})",
                          "Give a PEM certificate and its matching private key.") from exc
    return context
