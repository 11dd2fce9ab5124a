"""team_benchmark: exploration by teams of 1, 2, 3 (--robots) simulated MAVs on one shared map,
on generated worlds (seeds --first-seed to --first-seed + --worlds - 1) and built-in ones, with
explore_sim.launch's defaults (strategy fbet, lockstep), --jobs runs at a time. A run whose
report.json exists in --out is not run again; a world with fewer starts than a team size is
left out for it. Printed: one row per world and team size (time to 95 %, its ratio to one
vehicle's on that world if --robots has 1, final coverage, collisions, the share of the steps with two goals
within the claim radius, idle time per vehicle, what each vehicle sends, the per-update time of
the vehicles' fbet_frontier in the first and last tenth of the run, of the vehicle whose last
tenth is slowest), then per team size
the distribution of the ratio over the generated worlds (median, 80th percentile, worst; a
run short of 95 % counts as the time limit: ">" or "<"). The coverage over time, median and
20-80 % band across the generated worlds per team size, goes to team_coverage.png.

--sharing adds, for teams of 2 or more, on-board maps that share scans (map_sharing:=scans,
lockstep) and the same over a faulty link (fbet_link_sim, realtime: --loss, --latency-s, one
outage of mav1 of --outage-s from --outage-start-s); their table gives each against central (one
fbet_server), the bytes each vehicle sends against its raw clouds, the scans lost for good, and
how long after the outage the vehicles' maps agree again (the cells one map knows and another
does not back to the level of the 20 s before it), and the cells both know in different states at
the end (the order in which the scans came).
"""
import argparse
import concurrent.futures
import os

import numpy as np

from fbet.bench.family_benchmark import distribution, plot, run_one, t95, worlds
from fbet.sim import world as world_mod


def main():
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--out", default="fbet_team")
    parser.add_argument("--worlds", type=int, default=8, help="generated worlds")
    parser.add_argument("--first-seed", type=int, default=0)
    parser.add_argument("--builtins", nargs="*", default=["office", "meeting_room"])
    parser.add_argument("--robots", nargs="+", type=int, default=[1, 2, 3])
    parser.add_argument("--time-limit-s", type=float, default=1200.0)
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--port", type=int, default=11600, help="first ROS master port")
    parser.add_argument(
        "--sharing",
        nargs="+",
        default=["central"],
        choices=["central", "scans", "faults"],
        help="map sharing",
    )
    parser.add_argument("--loss", type=float, default=0.2, help="faults: probability a scan is lost")
    parser.add_argument("--latency-s", type=float, default=0.2, help="faults: latency of the link, s")
    parser.add_argument("--outage-start-s", type=float, default=60.0, help="faults: mav1's outage begins, s")
    parser.add_argument("--outage-s", type=float, default=30.0, help="faults: mav1's outage lasts, s")
    parser.add_argument("extra", nargs="*", help="more explore_sim.launch arguments (name:=value)")
    args = parser.parse_args()
    family = [(name, path) for name, path in worlds(args)]
    starts = {name: len(world_mod.load_world(path).starts) for name, path in family}
    cases = [
        (name, path, n, mode)
        for name, path in family
        for n in args.robots
        if n <= starts[name]
        for mode in args.sharing
        if mode == "central" or n > 1
    ]
    jobs = [
        (
            path,
            "fbet",
            os.path.join(args.out, "%s_%d" % (name, n) + ("" if mode == "central" else "_" + mode)),
            args.time_limit_s,
            args.port + i,
            ["robots:=%d" % n] + sharing_args(mode, args) + args.extra,
        )
        for i, (name, path, n, mode) in enumerate(cases)
    ]
    with concurrent.futures.ThreadPoolExecutor(args.jobs) as pool:
        results = list(pool.map(run_one, jobs))
    all_runs = {(name, n, mode): r for (name, _, n, mode), r in zip(cases, results)}
    runs = {(name, n): r for (name, n, mode), r in all_runs.items() if mode == "central"}
    text = table(family, args, runs)
    if len(args.sharing) > 1:
        text += "\n\n" + sharing_table(family, args, all_runs)
    with open(os.path.join(args.out, "team.md"), "w") as f:
        f.write(text + "\n")
    print(text)


def sharing_args(mode, args):
    if mode == "central":
        return []
    if mode == "scans":
        return ["map_sharing:=scans"]
    outage = "mav1:%g:%g" % (args.outage_start_s, args.outage_s)
    return [
        "map_sharing:=scans",
        "link:=true",
        "realtime:=true",
        "link_loss:=%g" % args.loss,
        "link_latency_s:=%g" % args.latency_s,
        "link_outages:=" + outage,
    ]


def agreement_after(r, args):
    """Seconds after the outage until the cells known by one map only are back to the level of
    the 20 s before it (their 90th percentile): the scans that did not cross are in. Cells both
    know in different states (the order of the scans) are not counted: they last until seen again.
    None if never, or without the series."""
    series = np.asarray(r.get("map_disagreement") or [], dtype=float).reshape(-1, 3)[:, :2]
    start, end = args.outage_start_s, args.outage_start_s + args.outage_s
    before = series[(series[:, 0] >= start - 20.0) & (series[:, 0] < start), 1]
    if not len(before):
        return None
    level = np.percentile(before, 90)
    after = series[(series[:, 0] >= end) & (series[:, 1] <= level)]
    return float(after[0, 0] - end) if len(after) else None


def sharing_table(family, args, runs):
    """On-board maps against one fbet_server, per world and team size."""
    lines = [
        "| world | vehicles | sharing | coverage | to 95 % | / central | collisions | sent per vehicle "
        "| of its clouds | scans lost / refused | maps agree after the outage | states differ at the end |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    ratios = {}
    for name, _ in family:
        for n in args.robots:
            central = runs.get((name, n, "central"))
            for mode in args.sharing:
                r = runs.get((name, n, mode))
                if mode == "central" or r is None:
                    continue
                t, reached = t95(r, args.time_limit_s)
                shown = "?"
                if central is not None:
                    tc, reached_c = t95(central, args.time_limit_s)
                    shown = ("" if reached and reached_c else "~ ") + "%.2f" % (t / tc)
                    ratios.setdefault((n, mode), []).append(t / tc)
                v = r["vehicles"]
                sent = np.mean([x["sent_bytes_per_s"] for x in v])
                clouds = np.mean([x.get("cloud_bytes_per_s", x["sent_bytes_per_s"]) for x in v])
                scans = [x.get("scans", {}) for x in v]
                recovery = agreement_after(r, args) if mode == "faults" else None
                series = r.get("map_disagreement") or [[0, 0, 0]]
                lines.append(
                    "| %s | %d | %s | %.1f %% | %s%.0f s | %s | %d | %.1f kB/s | %.2f %% | %d / %d"
                    " | %s | %d |"
                    % (
                        name,
                        n,
                        mode,
                        100 * r["final_coverage"],
                        "" if reached else "> ",
                        t,
                        shown,
                        r["collisions"],
                        sent / 1e3,
                        100 * sent / clouds if clouds else float("nan"),
                        sum(x.get("lost", 0) for x in scans),
                        sum(x.get("refused", 0) for x in scans),
                        "-" if mode != "faults" else ("never" if recovery is None else "%.0f s" % recovery),
                        series[-1][2],
                    )
                )
    lines += ["", "Time to 95 % against central (median / 80th percentile / worst, all worlds):", ""]
    lines += ["| vehicles | sharing | worlds | ratio |", "| --- | --- | --- | --- |"]
    for (n, mode), v in sorted(ratios.items()):
        d = distribution(v)
        lines.append("| %d | %s | %d | %.2f / %.2f / %.2f |" % (n, mode, len(v), d[0], d[1], d[2]))
    return "\n".join(lines)


def table(family, args, runs):
    lines = [
        "| world | vehicles | coverage | to 95 % | / one vehicle | path (total) | "
        "collisions (with vehicles) | goals within claim radius | idle per vehicle | sent per vehicle | "
        "fbet_frontier per update |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    ratios = {n: [] for n in args.robots if n > 1}
    curves = {n: [] for n in args.robots}
    failed = []
    for name, _ in family:
        one = runs.get((name, 1))
        for n in args.robots:
            if (name, n) not in runs:
                continue
            r = runs[(name, n)]
            if r is None:
                failed.append("%s/%d" % (name, n))
                continue
            t, reached = t95(r, args.time_limit_s)
            shown = "?"
            if one is not None and n > 1:
                t1, reached_1 = t95(one, args.time_limit_s)
                if reached or reached_1:
                    ratio = t / t1
                    shown = {(True, True): "", (False, True): "> ", (True, False): "< "}[
                        reached, reached_1
                    ] + "%.2f" % ratio
                    if name.startswith("gen"):
                        ratios[n].append(ratio)
            if name.startswith("gen"):
                curves[n].append(r["curve"])
            vehicles = r["vehicles"]
            tenths = [v for node, v in r["per_update"].items() if node.endswith("fbet_frontier") and v]
            slowest = max(tenths, key=lambda v: v["last_tenth_ms"]) if tenths else None
            lines.append(
                "| %s | %d | %.1f %% | %s%.0f s | %s | %.0f m | %d (%d) | %.1f %% | %.0f s | %.0f kB/s | %s |"
                % (
                    name,
                    n,
                    100 * r["final_coverage"],
                    "" if reached else "> ",
                    t,
                    shown if n > 1 else "1",
                    r["path_length_m"],
                    r["collisions"],
                    sum(v["vehicle_collisions"] for v in vehicles),
                    100 * r["goals_within_claim_radius"],
                    np.mean([v["idle_s"] for v in vehicles]),
                    np.mean([v["sent_bytes_per_s"] for v in vehicles]) / 1e3,
                    "-"
                    if slowest is None
                    else "%.1f -> %.1f ms" % (slowest["first_tenth_ms"], slowest["last_tenth_ms"]),
                )
            )
    lines += [
        "",
        "Time to 95 % as a ratio to one vehicle's on the same generated world (median / 80th percentile / "
        "worst):",
        "",
        "| vehicles | worlds | ratio |",
        "| --- | --- | --- |",
    ]
    for n, v in ratios.items():
        if v:
            d = distribution(v)
            lines.append("| %d | %d | %.2f / %.2f / %.2f |" % (n, len(v), d[0], d[1], d[2]))
    if failed:
        lines += ["", "runs without a report: %s" % ", ".join(failed)]
    plot(
        os.path.join(args.out, "team_coverage.png"),
        curves,
        args.time_limit_s,
        lambda n, worlds: "%d vehicle%s (%d worlds)" % (n, "" if n == 1 else "s", worlds),
        "teams on generated worlds: median and 20-80 % band",
    )
    return "\n".join(lines)
