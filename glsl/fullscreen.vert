#version 430
// One triangle covering the viewport (no vertex buffer: gl_VertexID 0..2), at clip depth
// FULLSCREEN_Z (default 0; the deferred lighting pass draws at the far plane, 1, and
// depth-tests GREATER so only samples a surface covers are shaded).
#ifndef FULLSCREEN_Z
#define FULLSCREEN_Z 0.0
#endif
void main() {
    vec2 p = vec2(float((gl_VertexID << 1) & 2), float(gl_VertexID & 2));
    gl_Position = vec4(p * 2.0 - 1.0, FULLSCREEN_Z, 1.0);
}
