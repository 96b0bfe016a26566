"""The one place an OpenGL context is created: headless EGL through moderngl.

Never create a context before a fork (service render servers create theirs inside
the child). The caller owns the returned context and releases it.
"""

from __future__ import annotations

import logging

import moderngl

from ..errors import GLContextError

log = logging.getLogger(__name__)

REQUIRED_GL_VERSION = 430  # compute shaders and SSBOs

INSTALL_HINT = ("install an EGL driver: on Debian/Ubuntu `apt-get install libegl1 "
                "libegl-mesa0 libgl1-mesa-dri` (Mesa llvmpipe, no GPU needed) or an NVIDIA "
                "driver with libEGL_nvidia")


# The sonames glcontext would find: naming them spares its two ctypes.util.find_library
# calls (each runs `ldconfig -p` in a subprocess, ~9 ms of start-up). GLCONTEXT_LINUX_LIBGL
# and GLCONTEXT_LINUX_LIBEGL still override them; a driver without these names falls back
# to glcontext's own search.
LIBRARY_SONAMES = {"libgl": "libGL.so.1", "libegl": "libEGL.so.1"}


def create_context() -> moderngl.Context:
    """A standalone OpenGL ≥ 4.3 core context on EGL, or GLContextError saying what to install."""
    try:
        try:
            ctx = moderngl.create_context(standalone=True, backend="egl",
                                          require=REQUIRED_GL_VERSION, **LIBRARY_SONAMES)
        except Exception:  # noqa: BLE001 - moderngl raises plain Exception
            # not these sonames here: let glcontext search as before
            ctx = moderngl.create_context(standalone=True, backend="egl",
                                          require=REQUIRED_GL_VERSION)
    except Exception as e:  # moderngl raises plain Exception for EGL failures
        raise GLContextError(f"cannot create an OpenGL {REQUIRED_GL_VERSION // 100}."
                             f"{REQUIRED_GL_VERSION % 100 // 10} context through EGL ({e}); "
                             f"{INSTALL_HINT}") from e
    log.debug("GL context: %s / %s", ctx.info.get("GL_RENDERER"), ctx.info.get("GL_VERSION"))
    return ctx


def make_current(ctx: moderngl.Context) -> moderngl.Context:
    """Make ``ctx`` the thread's current context; call it before every batch of GL calls.

    moderngl never switches contexts by itself: every call goes to whichever context was
    made current last (a new standalone context is made current when it is created). With
    two contexts in one process, the first one's object names then address the second
    one's objects (a different buffer of another size: ``malloc(): invalid size``, or a
    wrong image). glcontext's ``__exit__`` does not restore the previous context (it
    leaves none current), so this enters and never exits.
    """
    ctx.__enter__()
    return ctx


def describe(ctx: moderngl.Context) -> str:
    return f"{ctx.info.get('GL_RENDERER')} (GL {ctx.version_code})"


def park_framebuffer(ctx: moderngl.Context):
    """Bind a 1×1 framebuffer owned by the context before framebuffers are released.

    moderngl re-binds ``ctx.fbo`` after creating any framebuffer; if that one was
    released, the re-bind names a deleted object (GL_INVALID_OPERATION). Standalone
    contexts have no screen to fall back to, so keep one tiny framebuffer in ``ctx.extra``.
    """
    extra = ctx.extra if isinstance(ctx.extra, dict) else {}
    fbo = extra.get("hdjade_park_fbo")
    if fbo is None:
        fbo = ctx.simple_framebuffer((1, 1))
        extra["hdjade_park_fbo"] = fbo
        ctx.extra = extra
    fbo.use()
