// Cube-map face directions and the accumulation-atlas layout (numpy twin:
// delegate/shading/sh.py cube_face_direction).
//
// Faces in GL order: 0 +X, 1 −X, 2 +Y, 3 −Y, 4 +Z, 5 −Z. A face point (s, t) ∈ [−1, 1]²
// has the *unnormalised* direction returned below (DESIGN §2.3).
//
// Atlas: a 2D texture of width 6N and height N·L (one row band per light). Face f of
// light l covers columns [f·N, (f+1)·N) and rows [l·N, (l+1)·N). Texel (i, j) inside a
// face (j from the texture's first row = GL's bottom row) has s = (i+0.5)/N·2−1,
// y = (j+0.5)/N·2−1 and t = −y: a face rendered with sh.py face_view_matrix() and a 90°
// projection lands at NDC (s, y) directly.
#ifndef HDJADE_CUBE_FACES_GLSL
#define HDJADE_CUBE_FACES_GLSL

#define CUBE_FACE_COUNT 6
#define CUBE_FACE_POS_X 0
#define CUBE_FACE_NEG_X 1
#define CUBE_FACE_POS_Y 2
#define CUBE_FACE_NEG_Y 3
#define CUBE_FACE_POS_Z 4
#define CUBE_FACE_NEG_Z 5

vec3 cube_face_direction(int face, vec2 st)
{
    float s = st.x;
    float t = st.y;
    switch (face) {
    case CUBE_FACE_POS_X: return vec3(1.0, -t, -s);
    case CUBE_FACE_NEG_X: return vec3(-1.0, -t, s);
    case CUBE_FACE_POS_Y: return vec3(s, 1.0, t);
    case CUBE_FACE_NEG_Y: return vec3(s, -1.0, -t);
    case CUBE_FACE_POS_Z: return vec3(s, -t, 1.0);
    default:              return vec3(-s, -t, -1.0);  // CUBE_FACE_NEG_Z
    }
}

// Face coordinates (s, y) of texel (i, j) of an N×N face: texel centres in (−1, 1).
// t = −y is what cube_face_direction() takes.
vec2 cube_texel_centre(ivec2 texel, int face_size)
{
    return (vec2(texel) + 0.5) / float(face_size) * 2.0 - 1.0;
}

#endif
