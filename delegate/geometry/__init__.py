"""Pure numpy geometry helpers (triangulation, normals); no pxr, no GL."""
