from delegate.cli import bench
from delegate.cli.main import build_parser


def test_bench_accuracy_is_registered_and_parses():
    args = build_parser().parse_args(["bench", "accuracy", "--quick", "--out", "/tmp/x"])
    assert args.quick and str(args.out) == "/tmp/x" and not args.refresh_references
    assert "accuracy" in bench.BENCHES


def test_bench_accuracy_sizes_flag_parses():
    args = build_parser().parse_args(["bench", "accuracy", "--sizes", "--out", "/tmp/x"])
    assert args.sizes and not args.quick
