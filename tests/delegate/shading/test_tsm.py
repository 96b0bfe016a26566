"""The tsm translucency term (glsl/include/translucency_tsm.glsl) against its numpy twin
(delegate/shading/tsm.py) and against diffusion theory's closed forms."""

from __future__ import annotations

import moderngl
import numpy as np
import pytest

from delegate.gl.bindings import Unit
from delegate.gl.uniforms import set_uniforms
from delegate.lighting.layout import distant_clip
from delegate.shading import tsm as T
from delegate.shading.medium import EXTRAPOLATION, SOURCE_DEPTH
from delegate.shading.presets import PRESETS

from .conftest import HARNESS, HARNESS_FUNCS
from .shading_helpers import pack, random_unit

SKIN = (np.array(PRESETS["skin1"].sigma_s), np.array(PRESETS["skin1"].sigma_a))
MARBLE = (np.array(PRESETS["marble"].sigma_s), np.array(PRESETS["marble"].sigma_a))


def jensen_dipole(r, s, a):
    """Jensen et al. 2001 eq. 4 with A = 1 (index-matched), per channel."""
    st = s + a
    tr = np.sqrt(3 * a * st)
    zr, zv = 1 / st, 1 / st + 4 / (3 * st)
    dr, dv = np.sqrt(r * r + zr * zr), np.sqrt(r * r + zv * zv)
    return (s / st) / (4 * np.pi) * (zr * (1 + tr * dr) * np.exp(-tr * dr) / dr ** 3
                                     + zv * (1 + tr * dv) * np.exp(-tr * dv) / dv ** 3)


def test_kernel_on_one_plane_is_jensens_dipole():
    r = np.geomspace(1e-3, 20.0, 60)
    xo = np.stack([r, np.zeros_like(r), np.zeros_like(r)], -1)
    for s, a in (SKIN, MARBLE):
        k = T.kernel(xo, [0, 0, 1], [0, 0, 0], [0, 0, 1], s, a)
        assert np.allclose(k, jensen_dipole(r[:, None], s, a), rtol=1e-9)


def test_kernel_integrates_to_the_dipole_reflectance():
    # ∫ R_d 2πr dr = α′/2 (1 + e^(−4/3·√(3(1−α′)))) e^(−√(3(1−α′))) (Jensen 2001, A = 1)
    r = np.geomspace(1e-5, 400.0, 20000)
    xo = np.stack([r, np.zeros_like(r), np.zeros_like(r)], -1)
    for s, a in (SKIN, MARBLE):
        k = T.kernel(xo, [0, 0, 1], [0, 0, 0], [0, 0, 1], s, a)
        total = np.trapezoid(k * 2 * np.pi * r[:, None], r, axis=0)
        alpha = s / (s + a)
        root = np.sqrt(3 * (1 - alpha))
        assert np.allclose(total, alpha / 2 * (1 + np.exp(-4 / 3 * root)) * np.exp(-root), rtol=2e-3)


def test_kernel_through_a_slab_is_the_four_term_multipole():
    # normal incidence on a slab of thickness d, exit on the far face straight through:
    # source z_r deep and its entry image, each imaged across the far extrapolated face
    s, a = SKIN
    st = s + a
    tr, zr, zb = np.sqrt(3 * a * st), SOURCE_DEPTH / st, EXTRAPOLATION / st
    for d in (2.0, 5.0, 10.0):
        k = T.kernel([0, 0, -d], [0, 0, -1], [0, 0, 0], [0, 0, 1], s, a)
        def flux(depth):            # a unit source this far behind the exit plane
            r1, r2 = depth, depth + 2 * zb
            return depth * (1 + tr * r1) * np.exp(-tr * r1) / r1 ** 3 + \
                (depth + 2 * zb) * (1 + tr * r2) * np.exp(-tr * r2) / r2 ** 3
        expect = s / st / (4 * np.pi) * (flux(d - zr) - flux(d + zr + 2 * zb))
        assert np.allclose(k, expect, rtol=1e-9)
        # and it exceeds the entry-side dipole read at the entry-to-exit distance by ≈ d/(z_r+z_b)
        assert np.all(k > jensen_dipole(np.array([d]), s, a))


def test_glsl_kernel_matches_numpy(glsl_eval):
    rng = np.random.default_rng(3)
    n = 256
    xo, xi = rng.uniform(-5, 5, (n, 3)), rng.uniform(-5, 5, (n, 3))
    no, L = random_unit(rng, n), random_unit(rng, n)
    s, a = rng.uniform(0.1, 3.0, (n, 3)), rng.uniform(0.001, 1.0, (n, 3))
    got = glsl_eval("tsm_kernel", np.stack([pack(xo), pack(no), pack(xi), pack(L), pack(s),
                                            pack(a)], 1))[:, 0, :3]
    want = np.array([T.kernel(xo[j], no[j], xi[j], L[j], s[j], a[j]) for j in range(n)])
    assert np.allclose(got, want, rtol=2e-3, atol=1e-7 * want.max())


def test_glsl_gather_matches_numpy(ctx, programs, glsl_eval):
    """A 32² capture of a lit disc of entry points on a tilted plane, its mips built by
    GL; the hierarchical gather at exit points behind it, against the numpy walk."""
    size, levels = 32, 4
    rng = np.random.default_rng(11)
    to_light = np.array([0.2, 0.3, 1.0]) / np.linalg.norm([0.2, 0.3, 1.0])
    clip = distant_clip(to_light, np.zeros(3), 4.0)
    # texel centres → world points on the plane z = 0.1·x (lit side) by inverting the clip
    ij = (np.stack(np.meshgrid(np.arange(size), np.arange(size)), -1) + 0.5) / size * 2 - 1
    inv = np.linalg.inv(clip)
    world = np.einsum("ij,hwj->hwi", inv, np.concatenate(
        [ij, np.zeros((size, size, 1)), np.ones((size, size, 1))], -1))[..., :3]
    covered = (ij ** 2).sum(-1) < 0.8
    flux = np.zeros((size, size, 4))
    flux[covered, :3] = rng.uniform(0.5, 1.0, (covered.sum(), 3))
    w = flux[..., :3].mean(-1)
    wpos = np.concatenate([world * w[..., None], w[..., None]], -1)
    textures = []
    normal = np.zeros((size, size, 4))
    normal[..., :3] = np.array([-0.1, 0.0, 1.0]) / np.linalg.norm([-0.1, 0.0, 1.0]) * w[..., None]
    reflected = np.zeros((size, size, 4))
    reflected[..., :3] = flux[..., :3] * 0.4
    for data, unit in ((flux, Unit.TSM_FLUX), (wpos, Unit.TSM_POSITION),
                       (reflected, Unit.TSM_REFLECTED), (normal, Unit.TSM_NORMAL)):
        tex = ctx.texture((size, size), 4, data.astype("f4").tobytes(), dtype="f4")
        tex.build_mipmaps()
        tex.filter = (moderngl.NEAREST_MIPMAP_NEAREST, moderngl.NEAREST)
        tex.use(unit)
        textures.append(tex)
    try:
        code, nin, nout = HARNESS_FUNCS["tsm_gather"]
        n = 24
        xo = rng.uniform(-2.5, 2.5, (n, 3)) - to_light * rng.uniform(0.5, 3.0, (n, 1))
        no = -to_light + rng.normal(0, 0.2, (n, 3))
        no /= np.linalg.norm(no, axis=1, keepdims=True)
        s, a = SKIN
        c = np.einsum("ij,nj->ni", clip, np.c_[xo, np.ones(n)])
        p = (c[:, :2] / c[:, 3:] * 0.5 + 0.5) * size
        chain = T.mip_chain(flux, wpos, levels)
        reflected_chain = T.mip_chain(reflected, normal, levels)
        texel0 = 2 * 4.0 / size
        full = T.gather(p, xo, no, to_light, s, a, chain, levels, texel0, reflected_chain)
        quarters = []
        for interleave, subsets in ((1, [None]), (4, [0, 1, 2, 3])):
            defines = {"TSM_SIZE": size, "TSM_INTERLEAVE": interleave}
            prog = programs.compute(HARNESS, {"FUNC": code, "IN_VEC4S": nin, "OUT_VEC4S": nout,
                                              **defines})
            set_uniforms(prog, {"u_tsm_levels": levels, "u_tsm_texel": [texel0] * 4,
                                "u_tsm_clip_from_world": np.stack([clip.T] * 4).astype("f4").tobytes()})
            for subset in subsets:
                col = np.full(n, -1.0 if subset is None else float(subset))
                out = glsl_eval("tsm_gather", np.stack([pack(xo, col), pack(no),
                                                        pack(np.tile(to_light, (n, 1))),
                                                        pack(np.tile(s, (n, 1))),
                                                        pack(np.tile(a, (n, 1)))], 1), **defines)
                got, got_bounce = out[:, 0, :3], out[:, 1, :3]
                want, want_bounce = T.gather(p, xo, no, to_light, s, a, chain, levels, texel0,
                                             reflected_chain, subset)
                assert want.max() > 0 and want_bounce.max() > 0
                assert np.allclose(got, want, rtol=5e-3, atol=1e-6 * want.max())
                assert np.allclose(got_bounce, want_bounce, rtol=5e-3, atol=1e-6 * want_bounce.max())
                if subset is not None:
                    quarters.append((want, want_bounce))
        # the four samples of a pixel together walk the whole block
        assert np.allclose(np.mean([q[0] for q in quarters], 0), full[0], rtol=1e-9)
        assert np.allclose(np.mean([q[1] for q in quarters], 0), full[1], rtol=1e-9)
    finally:
        for tex in textures:
            tex.release()


def test_walk_covers_the_top_block_once():
    """The weighted texels of every level tile the coarsest level's 3×3 block exactly:
    Σ weight·4^l = (3·2^(L−1))², and the level-0 texels around p are visited at level 0."""
    size, levels = 256, 6
    for p in ((100.3, 140.7), (127.9, 128.1), (130.5, 120.5)):
        visits = list(T.walk(p, levels, size))
        area = sum(w * 4 ** lev for lev, _, w in visits)
        assert area == pytest.approx((T.BLOCK * 2 ** (levels - 1)) ** 2, rel=1e-12)
        level0 = {tuple(t) for lev, t, w in visits if lev == 0}
        near = {(int(np.floor(p[0])) + dx, int(np.floor(p[1])) + dy)
                for dx in (-1, 0, 1) for dy in (-1, 0, 1)}
        assert near == level0
        assert all(0 < w <= 1 for _, _, w in visits)
        # the four interleaved subsets partition the walk
        quarters = [list(T.walk(p, levels, size, s)) for s in range(4)]
        assert sum(len(q) for q in quarters) == len(visits)


def test_interreflection_closure_is_the_bounce_series():
    """Σ(ρF)ⁿ summed term by term; none on a convex prim (F = 0); capped in a cavity."""
    rho, f = np.array([0.93, 0.5, 0.1]), 0.213
    series = sum((rho * f) ** n for n in range(200))
    assert np.allclose(T.interreflection_closure(rho, f), series, rtol=1e-12)
    assert np.allclose(T.interreflection_closure(rho, 0.0), 1.0)
    assert np.allclose(T.interreflection_closure([1.0, 1.0, 1.0], 1.0), 1.0 / (1.0 - T.MAX_RHO_F))


def test_glsl_interreflection_closure_matches_numpy(glsl_eval):
    rng = np.random.default_rng(5)
    rho, f = rng.uniform(0.0, 1.0, (256, 3)), rng.uniform(-0.2, 1.2, 256)
    got = glsl_eval("tsm_closure", pack(rho, f)[:, None, :])[:, 0, :3]
    assert np.allclose(got, T.interreflection_closure(rho, f[:, None]), rtol=1e-5)
