"""Texture decoding errors are typed (TextureReadError naming the file), never an
IndexError from OpenImageIO's error string being read twice."""

import pytest

from delegate.io.texture_image import TextureReadError, read_texture_image


@pytest.mark.parametrize("content", [None, b"\xff\xd8\xff\xe0 not really a jpeg"],
                         ids=["missing", "corrupt"])
def test_unreadable_texture_is_a_typed_error_naming_the_file(tmp_path, content):
    path = tmp_path / "palette.jpg"
    if content is not None:
        path.write_bytes(content)
    with pytest.raises(TextureReadError) as info:
        read_texture_image(str(path))
    assert info.value.path == str(path) and str(info.value).startswith(f"{path}: ")
    assert len(str(info.value)) > len(f"{path}: ")       # OIIO's reason, first line
