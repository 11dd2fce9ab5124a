"""When the team benchmark says the maps agree again after an outage."""

from types import SimpleNamespace

from fbet.bench.team_benchmark import agreement_after

OUTAGE = SimpleNamespace(outage_start_s=30.0, outage_s=10.0)


def run(series):
    return {"map_disagreement": series}


def test_the_cells_known_by_one_map_only_decide_not_the_states():
    # Before the outage: 100-200 cells in flight. During it, thousands; 3 s after it, back to 150,
    # while the cells both maps know in different states (order effects) stay high for good.
    series = [[t, 100 + 10 * (t % 11), 50] for t in range(30)]
    series += [[t, 5000, 50] for t in range(30, 43)]
    series += [[t, 150, 900] for t in range(43, 60)]
    assert agreement_after(run(series), OUTAGE) == 3.0


def test_never_when_the_missing_scans_never_arrive():
    series = [[t, 100, 0] for t in range(30)] + [[t, 4000, 0] for t in range(30, 60)]
    assert agreement_after(run(series), OUTAGE) is None


def test_none_without_a_series_before_the_outage():
    assert agreement_after(run([]), OUTAGE) is None
    assert agreement_after(run([[t, 0, 0] for t in range(40, 60)]), OUTAGE) is None
