"""The docs pages' bench blocks (delegate/bench/doc_block.py) and ``hdjade bench --doc``."""

import pytest

from delegate.bench import doc_block
from delegate.bench.figure_report import figure_summary
from delegate.cli import bench
from delegate.cli.main import main
from delegate.errors import OutputError

BEFORE = "# Page\r\n\r\nσ′ kept as is — ² ✓\n\n"
OLD_A = "\nold table a\n| x |\n"
BETWEEN = "\nprose between the blocks\n\n"
OLD_B = "\n```sh\nhdjade bench b\n```\n\n| old table b |\n\n"
AFTER = "\ntrailing text, no final newline"


def page() -> str:
    return (BEFORE + "<!-- bench:a -->" + OLD_A + "<!-- /bench:a -->" + BETWEEN
            + "<!-- bench:b -->" + OLD_B + "<!-- /bench:b -->" + AFTER)


def test_write_block_replaces_one_block_and_keeps_every_other_byte(tmp_path):
    path = tmp_path / "page.md"
    path.write_bytes(page().encode("utf-8"))
    doc_block.write_block(path, "a", "hdjade bench a --doc page.md", "| new |\n|---|\n| 1 |\n")
    new = path.read_bytes()
    head = (BEFORE + "<!-- bench:a -->").encode("utf-8")
    tail = ("<!-- /bench:a -->" + BETWEEN + "<!-- bench:b -->" + OLD_B + "<!-- /bench:b -->"
            + AFTER).encode("utf-8")
    body = "\n```sh\nhdjade bench a --doc page.md\n```\n\n| new |\n|---|\n| 1 |\n\n"
    assert new == head + body.encode("utf-8") + tail
    assert b"old table a" not in new and new.count(b"old table b") == 1


def test_rewriting_a_block_with_its_own_text_is_the_identity():
    text = page()
    once = doc_block.replace_block(text, "b", "hdjade bench b", "| old table b |")
    assert once == text
    assert doc_block.replace_block(once, "b", "hdjade bench b", "| old table b |") == once


def test_a_report_without_a_table_is_fenced():
    block = doc_block.block_text("hdjade bench service", "service bench: 48 frames\n  ratio 1.1")
    assert block == ("\n```sh\nhdjade bench service\n```\n\n```text\nservice bench: 48 frames"
                     "\n  ratio 1.1\n```\n\n")


@pytest.mark.parametrize("text, why", [
    ("no markers here\n", "found 0 and 0"),
    ("<!-- bench:a -->x<!-- /bench:a --><!-- bench:a -->y<!-- /bench:a -->", "found 2 and 2"),
    ("<!-- /bench:a -->x<!-- bench:a -->", "comes before"),
])
def test_a_page_without_exactly_one_block_is_an_error_and_stays_unchanged(tmp_path, text, why):
    path = tmp_path / "page.md"
    path.write_text(text)
    with pytest.raises(OutputError, match=why) as e:
        doc_block.write_block(path, "a", "hdjade bench a", "table")
    assert str(path) in str(e.value)
    assert path.read_text() == text


def test_bench_doc_flag_writes_the_report_and_the_exact_command(tmp_path, monkeypatch, capsys):
    monkeypatch.setitem(bench.BENCHES, "fake",
                        ("a fake bench", lambda p: p.add_argument("--n", type=int, default=1),
                         lambda args: f"| n |\n|---|\n| {args.n} |"))
    path = tmp_path / "bench page.md"
    path.write_text("intro\n<!-- bench:fake-3 -->\n<!-- /bench:fake-3 -->\noutro\n")
    argv = ["bench", "fake", "--n", "3", "--doc", str(path), "--doc-block", "fake-3"]
    assert main(argv) == 0
    assert path.read_text() == ("intro\n<!-- bench:fake-3 -->\n```sh\nhdjade bench fake --n 3 "
                                f"--doc '{path}' --doc-block fake-3\n```\n\n| n |\n|---|\n| 3 |"
                                "\n\n<!-- /bench:fake-3 -->\noutro\n")
    assert "| 3 |" in capsys.readouterr().out


def _figure_record(light, method, relmse, ratio):
    return {"figure": "bunny", "light": light, "material": "skin1", "method": method,
            "reference_spp": 4096, "relmse": relmse, "relmse_object": 2 * relmse,
            "relmse_binned": relmse / 2, "mean_ratio": ratio, "ms_per_frame": 150.4,
            "ms_static": 75.6}


def test_figure_summary_lists_back_light_first_and_marks_a_missed_ratio_bar():
    records = [_figure_record(light, method, relmse, ratio)
               for light, ratios in (("front", (1.3, 1.0, 1.0)), ("back", (0.9, 0.9, 1.3)))
               for method, relmse, ratio in (("default", 0.002, ratios),
                                             ("final", 0.001, ratios),
                                             ("seed", 0.02, (0.6, 1.0, 1.8)),
                                             ("direct", 0.008, (0.5, 0.5, 0.5)))]
    rows = figure_summary(records).splitlines()[2:]
    assert rows[0].startswith("| bunny back skin1 (4096) | **0.0020 (0.004)** | 0.0010 | "
                              "0.90/0.90/1.30 | 150 / 76 | 0.0200 (0.040) |")
    assert rows[0].endswith("| direct 0.0080 |")          # final is the default's own plan
    assert rows[1].startswith("| bunny front skin1 (4096) | **0.0020 (0.004)** ✗ |")
