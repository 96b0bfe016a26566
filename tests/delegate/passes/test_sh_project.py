"""delegate/passes/sh_project.py + glsl/sh_project.comp: the GPU SH projection against
the numpy twin (delegate/shading/sh.py project_cubemap_atlas)."""

from __future__ import annotations

import moderngl
import numpy as np
import pytest

from delegate.passes.sh_project import ShProjectPass, coefficient_buffer_size
from delegate.shading import sh


@pytest.fixture
def project(ctx, program_cache):
    p = ShProjectPass(ctx, program_cache)
    yield p
    p.release()


def unit(v):
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def gpu_project(ctx, project, atlas, n, light_count):
    texture = ctx.texture((6 * n, n * light_count), 4, atlas.astype("f4").tobytes(), dtype="f4")
    buffer = project.run(texture, n, light_count)
    coeffs = project.read(buffer, light_count)
    buffer.release()
    texture.release()
    return coeffs


@pytest.mark.parametrize("n", [8, 16])
def test_gpu_projection_matches_numpy(ctx, project, n):
    light_count = 2
    atlas = np.random.default_rng(n).random((n * light_count, 6 * n, 4)).astype("f4")
    gpu = gpu_project(ctx, project, atlas, n, light_count)
    for light in range(light_count):
        ref = sh.project_cubemap_atlas(atlas, n, light)
        # relative to the band's largest coefficient (random data makes some L_k ≈ 0)
        assert np.abs(gpu[light] - ref).max() <= 1e-5 * np.abs(ref).max()


def test_constant_map_gives_pi_everywhere(ctx, project):
    n = 8
    coeffs = gpu_project(ctx, project, np.ones((n, 6 * n, 4)), n, 1)[0]
    normals = np.random.default_rng(1).normal(size=(100, 3))
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    np.testing.assert_allclose(sh.sh_irradiance(coeffs, normals), np.pi, atol=1e-4)


def test_single_lit_texel_projects_to_a_lobe_pointing_at_it(ctx, project):
    n, light_count = 8, 2
    lit = [(2, 5, 2), (5, 1, 6)]  # (face, i, j) per light band
    atlas = np.zeros((n * light_count, 6 * n, 4), np.float32)
    for light, (face, i, j) in enumerate(lit):
        atlas[light * n + j, face * n + i, :3] = 1.0
    coeffs = gpu_project(ctx, project, atlas, n, light_count)
    search = sh.fibonacci_sphere(40000)  # ≈ 1° spacing
    c = sh.texel_centres(n)
    h = 1.0 / n
    for light, (face, i, j) in enumerate(lit):
        s, t = c[i], -c[j]
        centre = sh.cube_face_direction(face, s, t)
        edges = sh.cube_face_direction(face, [s - h, s + h, s, s], [t, t, t - h, t + h])
        half_texel = np.arccos(np.clip(unit(edges) @ unit(centre), -1, 1)).min()
        peak = search[np.argmax(sh.sh_radiance(coeffs[light], search)[:, 0])]
        assert np.arccos(min(1.0, peak @ unit(centre))) < half_texel


def test_reads_half_float_framebuffer_texture_with_any_filter(ctx, project):
    n, light_count = 4, 3
    texture = ctx.texture((6 * n, n * light_count), 4, dtype="f2")
    # mipmap min filter without mipmaps: incomplete for texture(), fine for the pass
    texture.filter = (moderngl.LINEAR_MIPMAP_LINEAR, moderngl.LINEAR)
    fbo = ctx.framebuffer(color_attachments=[texture])
    colours = [(0.5, 1.0, 2.0), (0.25, 0.0, 4.0), (1.0, 1.0, 1.0)]
    for light, colour in enumerate(colours):
        fbo.viewport = (0, light * n, 6 * n, n)
        fbo.clear(*colour, 1.0, viewport=fbo.viewport)
    buffer = project.run(texture, n, light_count)
    coeffs = project.read(buffer, light_count)
    for obj in (buffer, fbo, texture):
        obj.release()
    l00 = sh.Y00 * 4 * np.pi  # ∫ Y00 dω for unit radiance
    np.testing.assert_allclose(coeffs[:, 0], np.array(colours) * l00, rtol=1e-5)
    np.testing.assert_allclose(coeffs[:, 1:], 0.0, atol=1e-5)


def test_reuses_a_caller_buffer_and_rejects_bad_sizes(ctx, project):
    n = 4
    texture = ctx.texture((6 * n, n), 4, np.ones((n, 6 * n, 4), "f4").tobytes(), dtype="f4")
    out = ctx.buffer(reserve=coefficient_buffer_size(1))
    assert project.run(texture, n, 1, out=out) is out
    assert project.read(out, 1)[0, 0] == pytest.approx([sh.Y00 * 4 * np.pi] * 3, rel=1e-5)
    with pytest.raises(ValueError, match="does not hold 2 light bands"):
        project.run(texture, n, 2)
    with pytest.raises(ValueError, match="bytes"):
        project.run(texture, n, 1, out=ctx.buffer(reserve=16))
    out.release()
    texture.release()
