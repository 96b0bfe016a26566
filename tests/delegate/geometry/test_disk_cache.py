"""The decimated-proxy disk cache: a second process (here: a second GpuMesh) gets the same
proxy without decimating."""

import numpy as np
import pytest

from delegate.dirty import Dirty
from delegate.geometry import disk_cache as proxy_cache
from delegate.gl.param import RenderParam
from delegate.prims.gpu_mesh import GpuMesh
from delegate.settings import RenderSettings
from tests.delegate.render.snapshots import sphere


def proxy_of(ctx, data, budget):
    param = RenderParam(ctx, RenderSettings())
    g = GpuMesh(data.prim_path, 0)
    g.sync(data, Dirty.ADDED, param)
    try:
        level = g.ensure_proxy(param, budget)
        return level.vertex_map.copy(), np.asarray(level.faces).copy(), level.error
    finally:
        g.finalize(param)
        param.release()


def test_second_build_reads_the_cache(ctx, tmp_path, monkeypatch):
    monkeypatch.setenv("HDJADE_CACHE_DIR", str(tmp_path))
    data = sphere(subdivisions=4)                         # 5120 triangles
    first = proxy_of(ctx, data, 1000)
    assert len(list((tmp_path / "proxies").glob("*.npz"))) == 1
    import fast_simplification
    monkeypatch.setattr(fast_simplification, "simplify",
                        lambda *a, **k: pytest.fail("decimated although cached"))
    second = proxy_of(ctx, data, 1000)
    assert np.array_equal(first[0], second[0]) and np.array_equal(first[1], second[1])
    assert first[2] == second[2] and 0.0 < first[2] < 0.05    # unit sphere, 1000 triangles
    assert len(first[1]) <= 1000
    assert proxy_cache.load(data.points, data.indices, 2000) is None   # budget is in the key
