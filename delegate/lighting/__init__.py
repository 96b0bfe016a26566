"""Lights, GL-free: the registry of light types (``kinds.py``) and the frame's light
layout (``layout.py``: which lights are shaded, their shadow tiles and uniforms)."""
