"""The GL layer: the one EGL context factory, the shader loader, resource wrappers."""
