// Vertex-stage helpers for drawing into tiles of an atlas.
#ifndef HDJADE_TILES_GLSL
#define HDJADE_TILES_GLSL

// Atlas tiling: a clip-space position of a full-viewport camera is squeezed into tile
// (col,row) of a grid; the four clip distances cut what falls outside that camera's
// frustum, so one instanced draw fills every tile (shadow faces, accumulation faces).
vec4 clip_to_tile(vec4 clip, ivec2 tile, ivec2 grid) {
    vec2 scale = 1.0 / vec2(grid);
    vec2 centre = -1.0 + (2.0 * vec2(tile) + 1.0) * scale;
    return vec4(clip.xy * scale + centre * clip.w, clip.z, clip.w);
}

// The same into a tile at (x, y) of side s texels in an atlas of ``atlas`` texels.
vec4 clip_to_rect(vec4 clip, ivec3 rect, ivec2 atlas) {
    vec2 scale = vec2(rect.z) / vec2(atlas);
    vec2 centre = -1.0 + (2.0 * vec2(rect.xy) + vec2(rect.z)) / vec2(atlas);
    return vec4(clip.xy * scale + centre * clip.w, clip.z, clip.w);
}

void set_tile_clip_distances(vec4 clip) {
    gl_ClipDistance[0] = clip.w - clip.x;
    gl_ClipDistance[1] = clip.w + clip.x;
    gl_ClipDistance[2] = clip.w - clip.y;
    gl_ClipDistance[3] = clip.w + clip.y;
}

#endif
