"""Where the service's bearer token comes from, and when the service may run without one.

``--token-file F`` (the file's content, surrounding whitespace stripped) or the
environment variable ``LABAN_TOKEN``. A token is at least 16 characters of printable
ASCII without spaces (it travels in an HTTP header). Error messages name the file or
the variable, never the token.

Binding to anything but a loopback address without a token is refused unless the
caller says ``--no-auth``: a service on the network must be opened on purpose.
"""

from __future__ import annotations

import ipaddress
import os
from pathlib import Path

from laban.lang.errors import Diagnostic, LabanError, Severity

__all__ = ["TOKEN_ENV", "MIN_TOKEN", "load_token", "is_loopback", "check_exposure"]

TOKEN_ENV = "LABAN_TOKEN"
MIN_TOKEN = 16


def _error(message: str, hint: str | None = None) -> LabanError:
    return LabanError(Diagnostic("RUN-E003", Severity.ERROR, message, None, hint))


def _checked(token: str, where: str) -> str:
    token = token.strip()
    if len(token) < MIN_TOKEN:
        raise _error(f"the token in {where} is shorter than {MIN_TOKEN} characters",
                     'make one with: python3 -c "import secrets; print(secrets.token_urlsafe(32))" > token')
    if not all(33 <= ord(c) < 127 for c in token):
        raise _error(f"the token in {where} must be printable ASCII without spaces")
    return token


def load_token(token_file: str | os.PathLike | None = None, env: dict[str, str] | None = None) -> str | None:
    """The token from ``token_file`` if given, else from ``$LABAN_TOKEN``, else None."""
    if token_file is not None:
        p = Path(token_file)
        try:
            text = p.read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError) as e:
            raise _error(f"cannot read the token file {str(p)!r}: {getattr(e, 'strerror', None) or e}") from None
        return _checked(text, f"{str(p)!r}")
    value = (os.environ if env is None else env).get(TOKEN_ENV)
    if value is None or not value.strip():
        return None
    return _checked(value, f"${TOKEN_ENV}")


def is_loopback(host: str) -> bool:
    """True for 127.0.0.0/8, ::1 and ``localhost``; any other name or address is not."""
    if host.lower() in ("localhost", "localhost."):
        return True
    try:
        return ipaddress.ip_address(host.strip("[]")).is_loopback
    except ValueError:
        return False


def check_exposure(host: str, token: str | None, no_auth: bool) -> None:
    """Refuse to serve ``host`` beyond loopback without a token, unless ``no_auth``."""
    if token is None and not no_auth and not is_loopback(host):
        raise _error(f"refusing to serve {host!r} without a token: anyone who reaches the port could use it",
                     f"give --token-file FILE (or ${TOKEN_ENV}), or --no-auth to serve without authentication")
