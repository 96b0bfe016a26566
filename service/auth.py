"""Who may use the API: the token, header first; the monitor's cookie after its first load.

Who uses it: ``api.create_app`` (the ``/api`` dependency :func:`require_token` and the
monitor page's :func:`first_load`). With a token configured, a request is authenticated by
``Authorization: Bearer <token>``, else by the ``hdjade_token`` cookie that the monitor's
first load (``/?token=…``) set — ``HttpOnly; SameSite=Strict`` — right before redirecting
to ``/``, so the token stays in no history entry, referrer or access log. ``?token=`` on an
``/api`` route is refused (it would land in logs and proxies). A state change that the
cookie authenticates must come from the page's own origin.
"""

from __future__ import annotations

import hmac
from urllib.parse import urlsplit

from fastapi import Request
from fastapi.responses import RedirectResponse

from .config import ServiceConfig
from .errors import Unauthorized

TOKEN_COOKIE = "hdjade_token"


def first_load(config: ServiceConfig, given: str) -> RedirectResponse:
    """``/?token=…``: set the cookie (the token checked first) and redirect to ``/``."""
    if config.token and not _same(given, config.token):
        raise Unauthorized("wrong token")
    page = RedirectResponse("/", status_code=303)
    if config.token:
        page.set_cookie(TOKEN_COOKIE, config.token, httponly=True, samesite="strict", path="/")
    return page


def require_token(config: ServiceConfig):
    """The token from the Authorization header, else the monitor's cookie (a request it
    authenticates that changes state must come from this origin: SameSite=Strict, and an
    Origin header, when sent, naming this host)."""
    def check(request: Request):
        if not config.token:
            return
        if "token" in request.query_params:
            raise Unauthorized("?token= is taken only by the monitor page's first load; send "
                               "Authorization: Bearer <token>")
        header = request.headers.get("authorization", "")
        if header.lower().startswith("bearer "):
            if _same(header[7:], config.token):
                return
        elif _same(request.cookies.get(TOKEN_COOKIE, ""), config.token):
            if request.method in ("GET", "HEAD") or _same_origin(request):
                return
            raise Unauthorized("a state change authenticated by the monitor's cookie must "
                               "come from the monitor's own origin")
        raise Unauthorized("missing or wrong token (Authorization: Bearer <token>)")
    return check


def _same(given: str, token: str) -> bool:
    return hmac.compare_digest(given.encode("utf-8", "surrogateescape"), token.encode())


def _same_origin(request: Request) -> bool:
    origin = request.headers.get("origin")
    if origin is None:
        return True
    return urlsplit(origin).netloc.lower() == request.headers.get("host", "").lower()
