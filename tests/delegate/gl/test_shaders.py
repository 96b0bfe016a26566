"""The GLSL loader (``delegate.gl.shaders``): ``#include`` expansion with ``#line``
directives, defines after ``#version``, driver logs mapped back to file:line, and the
include errors."""

import pytest

from delegate.errors import ShaderCompileError
from delegate.gl import bindings, shaders
from delegate.gl.shaders import preprocess


def _after_defines(text):
    """The expansion's lines from its first ``#line`` (before it: #version and defines)."""
    lines = text.splitlines()
    return lines[next(i for i, t in enumerate(lines) if t.startswith("#line ")):]


def _original(root, name):
    """A file's lines, or a generated include's (``generated/…``: the registries' text)."""
    if name.startswith(shaders.GENERATED):
        return shaders.generators()[name.removeprefix(shaders.GENERATED)]().splitlines()
    return (root / name).read_text().splitlines()


def _write(root, name, text):
    path = root / name
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)


@pytest.fixture
def root(tmp_path):
    _write(tmp_path, "main.frag", "#version 430\n"
                                  "// top\n"
                                  '#include "include/a.glsl"\n'
                                  "out vec4 c;\n"
                                  "\n"
                                  "void main() { c = vec4(A(), B, 0, 1); }\n")
    _write(tmp_path, "include/a.glsl", "#version 430\n"
                                       '#include "include/b.glsl"\n'
                                       "float A() { return 1.0; }\n")
    _write(tmp_path, "include/b.glsl", "const float K = 2.0;\n"
                                       "const float L = 3.0;\n")
    return tmp_path


def test_includes_expand_with_line_directives_and_defines_after_version(root):
    src = preprocess("main.frag", {"B": 0.5, "FLAG": True, "N": 3}, root=root)
    assert src.files == ["main.frag", "include/a.glsl", "include/b.glsl"]
    table = [f"#define {k} {shaders._glsl_value(v)}" for k, v in bindings.glsl_defines().items()]
    assert src.text.splitlines() == [
        "#version 430", *table,
        "#define B 0.5", "#define FLAG 1", "#define N 3",
        "#line 2 0",
        "// top",
        "#line 1 1",
        "#line 2 1",                   # a.glsl's own #version: dropped, line kept
        "#line 1 2",
        "const float K = 2.0;", "const float L = 3.0;",
        "#line 3 1",                   # back in a.glsl after the include
        "float A() { return 1.0; }",
        "#line 4 0",                   # back in main.frag
        "out vec4 c;", "", "void main() { c = vec4(A(), B, 0, 1); }",
    ]


def test_every_source_line_keeps_its_file_and_number(root):
    """Replaying the #line directives gives each emitted source line its origin."""
    src = preprocess("main.frag", root=root)
    originals = {name: (root / name).read_text().splitlines() for name in src.files}
    file_id, line = 0, 1
    checked = 0
    for text in _after_defines(src.text):
        if text.startswith("#line "):
            _, n, f = text.split()
            line, file_id = int(n), int(f)
            continue
        assert originals[src.files[file_id]][line - 1] == text
        line += 1
        checked += 1
    assert checked == 7


def test_driver_logs_map_to_file_and_line(root):
    src = preprocess("main.frag", root=root)
    assert src.locate("0:3(12): error: syntax error") == ("main.frag", 3)
    assert src.locate("2:1(7): error: `K' redeclared") == ("include/b.glsl", 1)
    assert src.locate("1(3) : error C0000: syntax error") == ("include/a.glsl", 3)   # NVIDIA
    assert src.locate("no location") == ("main.frag", None)
    assert src.locate("7:1(1): error") == ("<source 7>", 1)


def test_edited_includes_are_read_again(root):
    first = preprocess("main.frag", root=root).text
    _write(root, "include/b.glsl", "const float K = 5.0;\n")
    second = preprocess("main.frag", root=root).text
    assert "const float K = 2.0;" in first and "const float L = 3.0;" in first
    assert "const float K = 5.0;" in second and "const float L" not in second


def test_missing_and_recursive_includes_name_the_file(root):
    _write(root, "missing.frag", '#version 430\n#include "include/nope.glsl"\n')
    with pytest.raises(ShaderCompileError, match="include file not found: include/nope.glsl"):
        preprocess("missing.frag", root=root)
    _write(root, "loop.frag", '#version 430\n#include "include/x.glsl"\n')
    _write(root, "include/x.glsl", '#include "include/y.glsl"\n')
    _write(root, "include/y.glsl", '#include "include/x.glsl"\n')
    with pytest.raises(ShaderCompileError, match="recursive #include: loop.frag → "
                                                 "include/x.glsl → include/y.glsl → include/x.glsl"):
        preprocess("loop.frag", root=root)
    _write(root, "noversion.frag", "// comment first\n#version 430\n")
    with pytest.raises(ShaderCompileError, match="first line must be #version"):
        preprocess("noversion.frag", root=root)


def test_every_shipped_program_expands_to_its_files_line_for_line():
    """The shipped glsl/ tree: each top-level shader's expansion, replayed through its
    #line directives, reproduces every line of every file it includes."""
    root = shaders.glsl_root()
    tops = [p for p in root.rglob("*") if p.suffix in (".vert", ".frag", ".comp")]
    assert len(tops) >= 10
    for top in tops:
        src = preprocess(str(top.relative_to(root)), root=root)
        originals = {name: _original(root, name) for name in src.files}
        file_id, line = 0, 1
        for text in _after_defines(src.text):
            if text.startswith("#line "):
                _, n, f = text.split()
                line, file_id = int(n), int(f)
            else:
                assert originals[src.files[file_id]][line - 1] == text, (top, src.files[file_id], line)
                line += 1
