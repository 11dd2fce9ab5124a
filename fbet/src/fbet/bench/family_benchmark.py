"""family_benchmark: exploration over a family of generated worlds (and the built-in ones), per
strategy, as distributions rather than single samples.

Each world (fbet.worldgen, seeds --first-seed to --first-seed + --worlds - 1, plus --builtins) is
explored with each strategy by explore_sim.launch with its defaults (lockstep, so a run depends
only on the world, the strategy and the code), --jobs runs at a time, each on a ROS master of its
own. A run whose report.json exists in --out is not run again. Printed: one row per world and
strategy, then per strategy the distribution over the worlds (median, 80th percentile, worst) of
the time to 95 % as a ratio to a baseline's on the same world (nearest, nearest_equipped, and the
oracle's time of a MAV that knew the world, bench/oracle.py), final
coverage, goal switches (moves of more than 1 m) per minute and collisions. A run that does not
reach 95 % counts as the time limit there (so its ratio is a bound, marked ">" or "<", and
enters the distribution as that bound). The coverage over time
(median and the 20-80 % band across the generated worlds) goes to family_coverage.png.
"""
import argparse
import concurrent.futures
import json
import os
import subprocess

import numpy as np

from fbet.bench import oracle
from fbet.sim import worldgen, world as world_mod


# Baselines given fbet's infrastructure, which is not a goal-selection rule: path lengths and the
# rule that blacklists a frontier cluster the camera cannot see (fbet's defaults). The plain
# "nearest" runs as the strategy is defined; "nearest_equipped" is the comparison that measures
# the strategy rather than the infrastructure.
VARIANTS = {"nearest_equipped": ("nearest", ["path_distance:=true", "cannot_see_cluster_radius_m:=1.5"])}
BASELINES = ("nearest", "nearest_equipped")
# fbet's targets per baseline (median, worst ratio of the time to 95 % over the generated worlds).
TARGETS = {"nearest": (0.8, 1.2), "nearest_equipped": (1.0, 1.0), "oracle": (1.6, 2.5)}


def run_one(job):
    world_file, name, out, time_limit_s, port, extra = job
    strategy, variant_args = VARIANTS.get(name, (name, []))
    extra = variant_args + extra
    report = os.path.join(out, "report.json")
    if not os.path.exists(report):
        os.makedirs(out, exist_ok=True)
        env = dict(os.environ, ROS_MASTER_URI="http://localhost:%d" % port)
        with open(os.path.join(out, "roslaunch.log"), "w") as log:
            subprocess.run(
                [
                    "roslaunch",
                    "-p",
                    str(port),
                    "fbet",
                    "explore_sim.launch",
                    "world_file:=" + world_file,
                    "strategy:=" + strategy,
                    "time_limit_s:=%g" % time_limit_s,
                    "output_dir:=" + out,
                ]
                + extra,
                stdout=log,
                stderr=subprocess.STDOUT,
                env=env,
                check=False,
            )
    if not os.path.exists(report):
        return None
    with open(report) as f:
        r = json.load(f)
    rows = np.loadtxt(os.path.join(out, "coverage.csv"), delimiter=",", skiprows=1, ndmin=2)
    r["curve"] = rows[:, :2]
    return r


def worlds(args):
    """(name, world file) of every world of the family, generated worlds written to --out."""
    os.makedirs(os.path.join(args.out, "worlds"), exist_ok=True)
    out = []
    for seed in range(args.first_seed, args.first_seed + args.worlds):
        path = os.path.join(args.out, "worlds", "gen%03d.yaml" % seed)
        worldgen.write(path, worldgen.generate(seed))
        out.append(("gen%03d" % seed, path))
    out += [(name, world_mod.world_path(name)) for name in args.builtins]
    return out


def t95(r, limit):
    """(time to 95 %, reached): the time limit, not reached, if the run stopped short."""
    t = r["time_to"]["95%"]
    return (t, True) if t is not None else (limit, False)


def distribution(values):
    v = np.asarray(values, dtype=float)
    return np.median(v), np.percentile(v, 80), v.max()


def main():
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--out", default="fbet_family")
    parser.add_argument("--worlds", type=int, default=20, help="generated worlds")
    parser.add_argument("--first-seed", type=int, default=0)
    parser.add_argument("--builtins", nargs="*", default=["office", "meeting_room", "small_room"])
    parser.add_argument(
        "--strategies",
        nargs="+",
        default=["fbet", "paper", "nearest", "nearest_equipped", "gain"],
        help="strategies, or %s" % ", ".join(VARIANTS),
    )
    parser.add_argument("--time-limit-s", type=float, default=1500.0)
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--port", type=int, default=11500, help="first ROS master port")
    parser.add_argument("extra", nargs="*", help="more explore_sim.launch arguments (name:=value)")
    args = parser.parse_args()
    family = worlds(args)
    jobs = [
        (
            path,
            strategy,
            os.path.join(args.out, "%s_%s" % (name, strategy)),
            args.time_limit_s,
            args.port + i,
            args.extra,
        )
        for i, ((name, path), strategy) in enumerate((w, s) for w in family for s in args.strategies)
    ]
    with concurrent.futures.ThreadPoolExecutor(args.jobs) as pool:
        results = list(pool.map(run_one, jobs))
    runs = {
        (name, s): r for ((name, _), s), r in zip(((w, s) for w in family for s in args.strategies), results)
    }
    for name, path in family:  # the reference a planner that knew the world would need (oracle.py)
        runs[(name, "oracle")] = {
            "time_to": {"95%": oracle_time(path, os.path.join(args.out, name + "_oracle.json"))}
        }
    for baseline in BASELINES + ("oracle",):
        if baseline in args.strategies + ["oracle"]:
            print(table(family, args, runs, baseline) + "\n")


def oracle_time(world_file, cache):
    """The oracle's time to 95 % of a world (s), computed once into cache."""
    if not os.path.exists(cache):
        with open(cache, "w") as f:
            json.dump(oracle.oracle(world_mod.load_world(world_file)), f)
    with open(cache) as f:
        return json.load(f)["time_s"]


def table(family, args, runs, baseline="nearest"):
    lines = [
        "| world | strategy | coverage | to 95 %% | / %s | path | goals | switches/min | collisions |"
        % baseline,
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    rows = {
        s: [] for s in args.strategies
    }  # (generated, ratio or None, coverage, switches, collisions, curve)
    failed = []
    for name, _ in family:
        base = runs.get((name, baseline))
        for s in args.strategies:
            r = runs.get((name, s))
            if r is None:
                failed.append("%s/%s" % (name, s))
                continue
            t, reached = t95(r, args.time_limit_s)
            ratio, shown = None, "?"
            if base is not None:
                tb, reached_b = t95(base, args.time_limit_s)
                # A run short of 95 % counts as the time limit: a bound on the ratio, not its value.
                if reached or reached_b:
                    ratio = t / tb
                    shown = {(True, True): "", (False, True): "> ", (True, False): "< "}[
                        reached, reached_b
                    ] + "%.2f" % ratio
            minutes = max(r["sim_time_s"], 1e-9) / 60.0
            rows[s].append(
                (
                    name.startswith("gen"),
                    ratio,
                    r["final_coverage"],
                    r["goal_switches"] / minutes,
                    r["collisions"],
                    r["curve"],
                )
            )
            lines.append(
                "| %s | %s | %.1f %% | %s%.0f s | %s | %.0f m | %d | %.1f | %d |"
                % (
                    name,
                    s,
                    100 * r["final_coverage"],
                    "" if reached else "> ",
                    t,
                    shown,
                    r["path_length_m"],
                    r["goals"],
                    r["goal_switches"] / minutes,
                    r["collisions"],
                )
            )

    def summary(s, generated):
        picked = [row for row in rows[s] if row[0] == generated]
        ratios = [row[1] for row in picked if row[1] is not None]
        return (
            len(picked),
            distribution(ratios) if ratios else (float("nan"),) * 3,
            [row[2] for row in picked],
            [row[3] for row in picked],
            sum(row[4] for row in picked),
        )

    lines += [
        "",
        "Time to 95 %% as a ratio to %s on the same world (median / 80th percentile / worst):" % baseline,
        "",
        "| worlds | strategy | t95 / %s | final coverage (median / worst) | "
        "switches per minute (median) | collisions |" % baseline,
        "| --- | --- | --- | --- | --- | --- |",
    ]
    for generated in (True, False):
        for s in args.strategies:
            n, d, coverage, switches, collisions = summary(s, generated)
            if n:
                lines.append(
                    "| %d %s | %s | %.2f / %.2f / %.2f | %.1f %% / %.1f %% | %.1f | %d |"
                    % (
                        n,
                        "generated" if generated else "built-in",
                        s,
                        d[0],
                        d[1],
                        d[2],
                        100 * np.median(coverage),
                        100 * min(coverage),
                        np.median(switches),
                        collisions,
                    )
                )
    if "fbet" in args.strategies and rows["fbet"]:
        median_target, worst_target = TARGETS[baseline]
        n, d, _, switches, _ = summary("fbet", True)
        coverage = [row[2] for row in rows["fbet"]]
        collisions = sum(row[4] for row in rows["fbet"])
        checks = [
            (
                "median time to 95 %% over the generated worlds <= %g x %s's" % (median_target, baseline),
                d[0] <= median_target,
                "%.3f" % d[0],
            ),
            (
                "no generated world above %g x %s's" % (worst_target, baseline),
                d[2] <= worst_target,
                "worst %.2f" % d[2],
            ),
            (
                "median goal switches <= 12 per minute",
                np.median(switches) <= 12.0,
                "%.1f" % np.median(switches),
            ),
            (
                ">= 99 % final coverage everywhere",
                min(coverage) >= 0.99,
                "worst %.1f %%" % (100 * min(coverage)),
            ),
            ("0 collisions", collisions == 0, "%d" % collisions),
        ]
        lines += ["", "Targets (strategy fbet):", "", "| target | met | fbet |", "| --- | --- | --- |"]
        lines += ["| %s | %s | %s |" % (name, "yes" if ok else "no", value) for name, ok, value in checks]
    if failed:
        lines += ["", "runs without a report: %s" % ", ".join(failed)]
    plot(
        os.path.join(args.out, "family_coverage.png"),
        {s: [row[5] for row in rows[s] if row[0]] for s in args.strategies},
        args.time_limit_s,
    )
    text = "\n".join(lines)
    with open(os.path.join(args.out, "family_%s.md" % baseline), "w") as f:
        f.write(text + "\n")
    return text


def plot(
    path,
    curves,
    limit,
    label=lambda s, n: "%s (%d worlds)" % (s, n),
    title="generated worlds: median and 20-80 % band",
):
    """Median coverage over time and its 20-80 % band across worlds, per key of curves (a
    strategy, or a team size), each line labelled label(key, worlds)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    grid = np.linspace(0.0, limit, 301)
    fig, ax = plt.subplots(figsize=(7, 4), dpi=100)
    for s, runs in curves.items():
        if not runs:
            continue
        # A run that ended (complete) keeps its last coverage.
        c = np.array([np.interp(grid, r[:, 0], r[:, 1]) for r in runs])
        (line,) = ax.plot(grid, 100 * np.median(c, axis=0), label=label(s, len(runs)))
        ax.fill_between(
            grid,
            100 * np.percentile(c, 20, axis=0),
            100 * np.percentile(c, 80, axis=0),
            color=line.get_color(),
            alpha=0.2,
        )
    ax.set_xlabel("simulated time (s)")
    ax.set_ylabel("coverage of free space (%)")
    ax.set_ylim(0, 100)
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend(loc="lower right")
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
