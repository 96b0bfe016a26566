from delegate.cli import bench
from delegate.cli.main import build_parser


def test_bench_accuracy_is_registered_and_parses():
    args = build_parser().parse_args(["bench", "accuracy", "--quick", "--out", "/tmp/x"])
    assert args.quick and str(args.out) == "/tmp/x" and not args.refresh_references
    assert "accuracy" in bench.BENCHES


def test_bench_accuracy_sizes_flag_parses():
    args = build_parser().parse_args(["bench", "accuracy", "--sizes", "--out", "/tmp/x"])
    assert args.sizes and not args.quick


def test_bench_accuracy_looks_flags_parse_and_unknown_cases_are_refused(capsys):
    from delegate.cli.main import main
    args = build_parser().parse_args(["bench", "accuracy", "--looks", "--cases",
                                      "sphere_back,dome_white", "--no-render"])
    assert args.looks and args.no_render and args.cases == "sphere_back,dome_white"
    assert main(["bench", "accuracy", "--looks", "--cases", "no_such_case", "--no-render"]) == 1
    err = capsys.readouterr().err
    assert "no_such_case" in err and "sphere_back" in err
