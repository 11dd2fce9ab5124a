"""The simulated radio link: loss, latency with jitter (reordering), bandwidth, outages."""
import pytest

from fbet.sim.link import MAX_BACKLOG_S, Link, parse_outages


def deliver_all(link, t_end=100.0):
    return link.due(t_end)


def test_every_copy_is_delivered_or_counted_lost():
    link = Link(["a", "b", "c"], loss=0.2, seed=1)
    for i in range(1000):
        link.send(0.01 * i, "a", i, 100)
    out = deliver_all(link)
    c = link.counts
    assert c["sent"] == 2000 and c["delivered"] == len(out)
    assert c["delivered"] + c["lost"] == c["sent"]
    assert 0.17 < c["lost"] / c["sent"] < 0.23
    assert {r for r, _ in out} == {"b", "c"}  # never back to the sender


def test_latency_delays_and_jitter_reorders():
    link = Link(["a", "b"], latency_s=0.2, jitter_s=0.1, seed=3)
    for i in range(50):
        link.send(0.01 * i, "a", i, 10)
    assert link.due(0.19) == []
    out = [m for _, m in deliver_all(link)]
    assert sorted(out) == list(range(50)) and out != sorted(out)


def test_an_outage_loses_what_is_sent_and_what_arrives_during_it():
    outages = parse_outages("b:1:2", ["a", "b"])
    link = Link(["a", "b"], latency_s=0.5, outages=outages)
    link.send(0.7, "a", "arrives in the outage", 10)
    link.send(1.5, "b", "sent in the outage", 10)
    link.send(3.5, "a", "after", 10)
    assert [m for _, m in deliver_all(link)] == ["after"]
    assert link.counts["outage"] == 2
    assert not link.reachable("b", 2.0) and link.reachable("b", 3.0)


def test_a_bandwidth_cap_queues_and_then_overflows():
    link = Link(["a", "b"], bandwidth_Bps=1000.0)
    link.send(0.0, "a", 1, 500)
    link.send(0.0, "a", 2, 500)
    assert [m for _, m in link.due(0.6)] == [1]  # the second waits behind the first
    for i in range(20):
        link.send(0.0, "a", i, 500)  # 10 s of data at once: the end does not fit the backlog
    assert link.counts["overflow"] > 0
    assert link.busy_until["a"] <= MAX_BACKLOG_S + 1.0


@pytest.mark.parametrize("text", ["mav1", "mav1:x:3", "nobody:1:2", "mav1:1:0", "mav1:-1:2", "mav1:1:2:3"])
def test_bad_outages_are_named(text):
    with pytest.raises(ValueError, match="outages"):
        parse_outages(text, ["mav0", "mav1"])


@pytest.mark.parametrize(
    "kwargs", [{"loss": 1.5}, {"loss": -0.1}, {"latency_s": float("nan")}, {"bandwidth_Bps": -1}]
)
def test_bad_link_parameters_are_refused(kwargs):
    with pytest.raises(ValueError):
        Link(["a", "b"], **kwargs)
