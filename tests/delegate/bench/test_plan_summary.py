"""bench plan's summary: auto within budget of final, the ms ratios, and the oracle (the
fastest rendered method within the budget of final), on constructed records."""

import pytest

from delegate.bench.plan import summarize


def _rec(case, method, relmse, ms):
    scene, light, material = case
    return {"scene": scene, "light": light, "material": material, "method": method,
            "relmse": relmse, "ms_per_frame": ms}


def test_oracle_is_the_fastest_method_within_budget():
    a, b = ("sphere", "back", "skin1"), ("torus", "front", "marble")
    records = [
        _rec(a, "final", 0.010, 100.0), _rec(a, "auto", 0.012, 80.0),
        _rec(a, "tier=opaque", 0.050, 20.0),          # over budget: never the oracle
        _rec(a, "tier=walk", 0.014, 50.0),            # within 0.005 of final: the oracle
        _rec(b, "final", 0.020, 60.0), _rec(b, "auto", 0.030, 30.0),   # auto over budget
        _rec(b, "tier=transmission", 0.040, 10.0),
    ]
    s = summarize(records, budget=0.005)
    rows = {r["case"]: r for r in s["cases"]}
    assert rows["sphere/back/skin1"]["oracle"] == "tier=walk"
    assert rows["sphere/back/skin1"]["oracle_ms_ratio"] == pytest.approx(0.5)
    assert rows["sphere/back/skin1"]["within_budget"] is True
    assert rows["torus/front/marble"]["oracle"] == "final"      # nothing cheaper holds
    assert rows["torus/front/marble"]["oracle_ms_ratio"] == pytest.approx(1.0)
    assert rows["torus/front/marble"]["within_budget"] is False
    assert (s["within_budget"], s["of"]) == (1, 2)
    assert s["median_ms_ratio"] == pytest.approx((0.8 + 0.5) / 2)
    assert s["median_oracle_ms_ratio"] == pytest.approx((0.5 + 1.0) / 2)
