"""Box mips by compute shader (delegate/gl/mips.py) equal the numpy box mean and the
driver's glGenerateMipmap at every level, for square and tiled-atlas shapes."""

import numpy as np
import pytest

from delegate.gl.mips import BoxMips, box_level, level_count, read_level


def _levels(ctx, tex):
    return [read_level(ctx, tex, level) for level in range(level_count(tex.size))]


@pytest.mark.parametrize("size", [(64, 64), (256, 64), (8, 2)])
def test_compute_box_mips_equal_numpy_and_glgeneratemipmap(ctx, program_cache, size):
    rng = np.random.default_rng(7)
    data = rng.random((size[1], size[0], 4), dtype=np.float32) * np.float32(1e3)
    ours = ctx.texture(size, 4, data.tobytes(), dtype="f4")
    driver = ctx.texture(size, 4, data.tobytes(), dtype="f4")
    mips = BoxMips(ctx, program_cache)
    mips.build([ours])
    mips.build([ours])                 # a rebuild (levels already allocated) is the same
    driver.build_mipmaps()
    expect = data
    for level, (got, gl) in enumerate(zip(_levels(ctx, ours), _levels(ctx, driver))):
        if level:
            expect = box_level(expect)
        np.testing.assert_allclose(got, expect, rtol=1e-5, err_msg=f"level {level}")
        np.testing.assert_allclose(got, gl, rtol=1e-5, err_msg=f"level {level}")
    assert len(_levels(ctx, ours)) == int(np.log2(max(size))) + 1
    ours.release()
    driver.release()


def test_box_mips_refuse_a_texture_they_cannot_store(ctx, program_cache):
    tex = ctx.texture((8, 8), 2, dtype="f4")
    with pytest.raises(ValueError, match="RGBA float32"):
        BoxMips(ctx, program_cache).build([tex])
    tex.release()
