"""The exploration report: coverage over time and its milestones, and the run's summary. numpy in,
files out (no rospy)."""
import json
import os

import numpy as np


def time_to(times, coverage, level):
    """First time at which coverage reached level (fraction), or None."""
    reached = np.nonzero(np.asarray(coverage) >= level)[0]
    return float(np.asarray(times)[reached[0]]) if len(reached) else None


def stage_stats(values):
    v = np.asarray(values, dtype=float)
    if len(v) == 0:
        return {"median": None, "p95": None}
    return {"median": float(np.median(v)), "p95": float(np.percentile(v, 95))}


def tenths(per_stage):
    """Median time per update (the sum of the stages) over the first and the last tenth of the
    updates, ms: whether an update costs more as the map grows; and each stage's median over
    them, which says where. None if the stages were not recorded once per update (lists of
    different lengths) or there are fewer than ten updates."""
    lengths = {len(v) for v in per_stage.values()}
    if len(lengths) != 1 or lengths.pop() < 10:
        return None
    stages = {name: np.asarray(v, dtype=float) for name, v in per_stage.items()}
    total = np.sum(list(stages.values()), axis=0)
    n = len(total) // 10
    return {
        "first_tenth_ms": float(np.median(total[:n])),
        "last_tenth_ms": float(np.median(total[-n:])),
        "first_tenth_by_stage_ms": {name: float(np.median(v[:n])) for name, v in stages.items()},
        "last_tenth_by_stage_ms": {name: float(np.median(v[-n:])) for name, v in stages.items()},
    }


def write(output_dir, run):
    """Writes coverage.csv, report.json, coverage.png and summary.txt; returns the summary text.

    run: dict with world, strategy, interface, times, coverage, trajectory (x, y, z, yaw per time, of each
    vehicle), path_length_m, goals (goal changes), goal_switches (changes by more than 1 m), stop_reason,
    collisions, stages {node: {stage: [ms]}}, peak_memory_mib {node: MiB}, map_file, wall_s; the team's
    (totals above): robots, vehicles (per vehicle: name, path_length_m, goals, goal_switches,
    collisions, vehicle_collisions, idle_s, waited_s, late_pose_frames (frames that fbet_frontier decided
    from a pose older than the frame), sent_bytes_per_s (what crosses the link: clouds, or with
    map_sharing scans the scans), cloud_bytes_per_s (its clouds), pose_drift_max_m: the largest offset
    of the pose estimate from the truth over the run, x, y, z) and goals_within_claim_radius
    (the fraction of the steps with two goals or more in which two were that close); optional:
    map_sharing (central or scans) and map_disagreement [(t, one, both)], each second: cells that
    one vehicle's map knows and another's does not, and cells both know in different states."""
    os.makedirs(output_dir, exist_ok=True)
    times, coverage = np.asarray(run["times"]), np.asarray(run["coverage"])
    robots = run["robots"]
    poses = np.asarray(run["trajectory"], dtype=float).reshape(len(times), 4 * robots)
    names = [v["name"] for v in run["vehicles"]]
    columns = (
        ["x_m", "y_m", "z_m", "yaw_rad"]
        if robots == 1
        else ["%s_%s" % (n, c) for n in names for c in ("x_m", "y_m", "z_m", "yaw_rad")]
    )
    np.savetxt(
        os.path.join(output_dir, "coverage.csv"),
        np.column_stack([times, coverage, poses]),
        delimiter=",",
        header=",".join(["sim_time_s", "coverage"] + columns),
        comments="",
        fmt="%.4f",
    )
    milestones = {"%d%%" % round(100 * lv): time_to(times, coverage, lv) for lv in (0.90, 0.95, 0.99)}
    stages = {node: {name: stage_stats(v) for name, v in per.items()} for node, per in run["stages"].items()}
    per_update = {node: tenths(per) for node, per in run["stages"].items()}
    summary = {
        k: run[k]
        for k in (
            "world",
            "strategy",
            "interface",
            "robots",
            "path_length_m",
            "goals",
            "goal_switches",
            "stop_reason",
            "collisions",
            "vehicles",
            "goals_within_claim_radius",
            "peak_memory_mib",
            "map_file",
            "wall_s",
            "resolution",
            "camera",
        )
    }
    summary.update(
        map_sharing=run.get("map_sharing", "central"),
        map_disagreement=run.get("map_disagreement", []),
        sim_time_s=float(times[-1]) if len(times) else 0.0,
        final_coverage=float(coverage[-1]) if len(coverage) else 0.0,
        time_to=milestones,
        stages=stages,
        per_update=per_update,
    )
    with open(os.path.join(output_dir, "report.json"), "w") as f:
        json.dump(summary, f, indent=2)
    _plot(
        os.path.join(output_dir, "coverage.png"),
        times,
        coverage,
        run["world"],
        run["strategy"] + ("" if robots == 1 else ", %d vehicles" % robots),
        milestones,
    )
    lines = [
        "fbet exploration: %s, strategy %s" % (run["world"], run["strategy"]),
        "  stopped            %s after %.1f s simulated (%.1f s wall)"
        % (run["stop_reason"], summary["sim_time_s"], run["wall_s"]),
        "  coverage           %.1f %% of the world's free cells" % (100 * summary["final_coverage"]),
        "  time to 90/95/99 %% %s"
        % " / ".join("-" if t is None else "%.1f s" % t for t in milestones.values()),
        "  path length        %.1f m, %d goals (%d moves of more than 1 m), %d collisions"
        % (run["path_length_m"], run["goals"], run["goal_switches"], run["collisions"]),
    ]
    for v in run["vehicles"] if robots > 1 else ():
        lines.append(
            "  %-18s path %.1f m, %d goals (%d moves of more than 1 m), %d collisions (%d with vehicles), "
            "idle %.1f s (%.1f s waiting for others), sends %.1f kB/s (%s; its clouds: %.0f kB/s)"
            % (
                v["name"],
                v["path_length_m"],
                v["goals"],
                v["goal_switches"],
                v["collisions"],
                v["vehicle_collisions"],
                v["idle_s"],
                v["waited_s"],
                v["sent_bytes_per_s"] / 1e3,
                "scans" if run.get("map_sharing") == "scans" else "clouds",
                v.get("cloud_bytes_per_s", v["sent_bytes_per_s"]) / 1e3,
            )
        )
    for v in run["vehicles"]:
        if any(v["pose_drift_max_m"]):
            lines.append(
                "  %-18s the pose estimate off the truth by up to %.2f / %.2f / %.2f m (x / y / z)"
                % (("pose drift" if robots == 1 else v["name"],) + tuple(v["pose_drift_max_m"]))
            )
    if run.get("map_disagreement"):
        series = np.asarray(run["map_disagreement"], dtype=int).reshape(-1, 3)
        lines.append(
            "  maps on board      cells known by one map only: %d at the end, %d at most; known by both in"
            " different states: %d at the end, %d at most"
            % (series[-1, 1], series[:, 1].max(), series[-1, 2], series[:, 2].max())
        )
    if robots > 1:
        lines.append(
            "  claims             two goals within the claim radius in %.1f %% of the steps with two or more"
            % (100 * run["goals_within_claim_radius"])
        )
    for node, per in stages.items():
        parts = ["%s %s/%s" % (name, _ms(s["median"]), _ms(s["p95"])) for name, s in per.items()]
        lines.append(
            "  %-18s %s (ms, median/p95); peak memory %.1f MiB"
            % (node, ", ".join(parts), run["peak_memory_mib"].get(node, float("nan")))
        )
        if per_update[node] is not None:
            lines.append(
                "  %-18s per update %.1f ms in the first tenth of the run, %.1f ms in the last"
                % ("", per_update[node]["first_tenth_ms"], per_update[node]["last_tenth_ms"])
            )
    lines.append("  output             %s (coverage.csv, coverage.png, report.json, map.bt)" % output_dir)
    text = "\n".join(lines)
    with open(os.path.join(output_dir, "summary.txt"), "w") as f:
        f.write(text + "\n")
    return text


def _ms(v):
    return "-" if v is None else "%.1f" % v


def _plot(path, times, coverage, world, strategy, milestones):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4), dpi=100)
    ax.plot(times, 100 * np.asarray(coverage), color="tab:blue")
    for label, t in milestones.items():
        if t is not None:
            ax.axvline(t, color="gray", linestyle=":", linewidth=1)
            ax.text(t, 3, " %s: %.0f s" % (label, t), rotation=90, va="bottom", fontsize=8, color="gray")
    ax.set_xlabel("simulated time (s)")
    ax.set_ylabel("coverage of free space (%)")
    ax.set_ylim(0, 100)
    ax.set_title("fbet exploration of %s, strategy %s" % (world, strategy))
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
