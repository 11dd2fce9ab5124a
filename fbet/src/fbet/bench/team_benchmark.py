"""team_benchmark: exploration by teams of 1, 2, 3 (--robots) simulated MAVs on one shared map,
on generated worlds (seeds --first-seed to --first-seed + --worlds - 1) and built-in ones, with
explore_sim.launch's defaults (strategy fbet, lockstep), --jobs runs at a time. A run whose
report.json exists in --out is not run again; a world with fewer starts than a team size is
left out for it. Printed: one row per world and team size (time to 95 %, its ratio to one
vehicle's on that world, final coverage, collisions, the share of the steps with two goals
within the claim radius, idle time per vehicle, what each vehicle sends, the per-update time of
the vehicles' fbet_frontier in the first and last tenth of the run, of the vehicle whose last
tenth is slowest), then per team size
the distribution of the ratio over the generated worlds (median, 80th percentile, worst; a
run short of 95 % counts as the time limit: ">" or "<"). The coverage over time, median and
20-80 % band across the generated worlds per team size, goes to team_coverage.png.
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
    parser.add_argument("extra", nargs="*", help="more explore_sim.launch arguments (name:=value)")
    args = parser.parse_args()
    if 1 not in args.robots:
        parser.error("the ratios are to one vehicle: --robots must include 1")
    family = [(name, path) for name, path in worlds(args)]
    starts = {name: len(world_mod.load_world(path).starts) for name, path in family}
    cases = [(name, path, n) for name, path in family for n in args.robots if n <= starts[name]]
    jobs = [
        (
            path,
            "fbet",
            os.path.join(args.out, "%s_%d" % (name, n)),
            args.time_limit_s,
            args.port + i,
            ["robots:=%d" % n] + args.extra,
        )
        for i, (name, path, n) in enumerate(cases)
    ]
    with concurrent.futures.ThreadPoolExecutor(args.jobs) as pool:
        results = list(pool.map(run_one, jobs))
    runs = {(name, n): r for (name, _, n), r in zip(cases, results)}
    text = table(family, args, runs)
    with open(os.path.join(args.out, "team.md"), "w") as f:
        f.write(text + "\n")
    print(text)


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
