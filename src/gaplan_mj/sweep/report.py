"""``gaplan-sweep report DIR``: what a sweep found, per setting.

Reads ``trials.jsonl`` (finished or partial) and writes ``report.md`` (a table per
setting, and per setting and problem set), ``report.json`` (the same numbers), a box plot
per metric (``report.png``) and one OMPL benchmark log per case (``ompl_logs/``, a
setting is a planner there; for ``ompl_benchmark_statistics.py`` and Planner Arena).

Success is ``reached`` (driven) or ``planned`` (plan only). The length ratio is the plan's
length over the exact shortest path of the disc (`trial.reference_m`): a true lower
bound, so a ratio below 1 would be a defect of the reference, and is flagged.
"""

from __future__ import annotations

import json
import statistics
from collections import defaultdict
from pathlib import Path

from ..benchmark.ompl_log import write_ompl_log
from ..exceptions import ConfigError
from .runner import META, TRIALS, read_lines

SUCCESS = ("reached", "planned")


def _median(xs: list[float]) -> float | None:
    return round(statistics.median(xs), 4) if xs else None


def _ratio(line: dict) -> float | None:
    plan, ref = line.get("plan") or {}, (line.get("trial") or {}).get("reference_m")
    if not plan.get("feasible") or not ref:
        return None
    return plan["length_m"] / ref


def aggregate(lines: list[dict]) -> dict:
    """``{setting: figures}`` over the lines given."""
    out = {}
    for name, ls in _by_setting(lines).items():
        ratios = [r for r in map(_ratio, ls) if r is not None]
        plans = [ln["plan"] for ln in ls if (ln.get("plan") or {}).get("feasible")]
        sims = [ln["sim"] for ln in ls if ln.get("sim")]
        reach = [s["reach_time_s"] for s in sims if s.get("reached") and s.get("reach_time_s") is not None]
        statuses: dict[str, int] = defaultdict(int)
        for ln in ls:
            statuses[ln["status"]] += 1
        out[name] = {
            "trials": len(ls), "success": sum(statuses[s] for s in SUCCESS), "success_rate": round(sum(statuses[s] for s in SUCCESS) / len(ls), 4),
            "statuses": dict(sorted(statuses.items())), "median_length_ratio": _median(ratios),
            "p90_length_ratio": round(sorted(ratios)[int(0.9 * (len(ratios) - 1))], 4) if ratios else None,
            "ratios_below_1": sum(r < 0.999 for r in ratios),
            "median_plan_s": _median([p["time_s"] for p in plans]), "median_generations": _median([p["generations"] for p in plans]),
            "median_traversal_s": _median([p["min_time_s"] for p in plans if p.get("min_time_s") is not None]),
            "driven": len(sims), "median_reach_s": _median(reach),
            "collisions": sum(int(s.get("collisions", 0)) for s in sims),
            "median_max_crosstrack_m": _median([s["max_crosstrack_m"] for s in sims if s.get("max_crosstrack_m") is not None]),
        }
    return dict(sorted(out.items()))


def _fmt(v) -> str:
    if v is None:
        return "–"
    return f"{v:.3f}" if isinstance(v, float) else str(v)


def _table(agg: dict, driven: bool) -> list[str]:
    cols = ["trials", "success", "median_length_ratio", "p90_length_ratio", "median_plan_s", "median_generations", "median_traversal_s"]
    if driven:
        cols += ["median_reach_s", "collisions", "median_max_crosstrack_m"]
    rows = ["| setting | " + " | ".join(c.replace("_", " ") for c in cols) + " |", "|---" * (len(cols) + 1) + "|"]
    for name, a in agg.items():
        vals = [f"{a['success']}/{a['trials']}" if c == "success" else f"{a[c]:g}" if c == "median_generations" and a[c] is not None
                else _fmt(a[c]) for c in cols]
        rows.append(f"| {name} | " + " | ".join(vals) + " |")
    return rows


def _ompl_logs(lines: list[dict], folder: Path) -> list[Path]:
    props = [("time", float), ("solved", bool), ("solution length", float), ("solution clearance", float),
             ("seed", int), ("generations", int), ("length ratio", float), ("status", str)]
    by_case: dict[str, dict[str, list[dict]]] = defaultdict(lambda: defaultdict(list))
    for ln in lines:
        plan = ln.get("plan") or {}
        by_case[ln["trial"]["case"]][ln["trial"]["setting"]].append({
            "time": plan.get("time_s", 0.0), "solved": bool(plan.get("feasible")), "solution length": plan.get("length_m"),
            "solution clearance": plan.get("min_clearance_m"), "seed": ln.get("seed") or 0, "generations": plan.get("generations"),
            "length ratio": _ratio(ln), "status": ln.get("status")})
    out = []
    for case, planners in sorted(by_case.items()):
        limit = max((r["time"] or 0.0) for runs in planners.values() for r in runs)
        out.append(write_ompl_log(folder / f"{case.replace('#', '_')}.log", f"gaplan_sweep_{case}", dict(sorted(planners.items())),
                                  props, time_limit_s=limit, setup=f"gaplan-sweep, case {case}"))
    return out


def write_report(sweep_dir: Path, out_dir: Path | None = None) -> tuple[list[Path], str]:
    """Write the report of the sweep in ``sweep_dir``; the files and the markdown text."""
    from ..output.plots import sweep_png

    sweep_dir = Path(sweep_dir)
    lines = [ln for ln in read_lines(sweep_dir / TRIALS) if ln.get("trial")]
    if not lines:
        raise ConfigError(f"{sweep_dir}: no {TRIALS} with finished trials there; is it a sweep's --out folder?")
    out_dir = Path(out_dir or sweep_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    meta = json.loads((sweep_dir / META).read_text()) if (sweep_dir / META).is_file() else {}
    agg = aggregate(lines)
    driven = any(a["driven"] for a in agg.values())
    by_set: dict[str, list[dict]] = defaultdict(list)
    for ln in lines:
        by_set[ln["trial"].get("problem_set") or "fixed"].append(ln)
    md = [f"# Sweep {meta.get('sweep', sweep_dir.name)}", "",
          f"{len(lines)} trials of {meta.get('trials', '?')} ({meta.get('state', 'unknown state')}); engine {meta.get('engine', '?')}, "
          f"{meta.get('workers', '?')} workers. Length ratio: plan length / exact shortest path of the disc.", "", "## Per setting", ""]
    md += _table(agg, driven)
    per_set = {ps: aggregate(ls) for ps, ls in sorted(by_set.items())}
    if len(per_set) > 1:
        for ps, a in per_set.items():
            md += ["", f"## Problem set `{ps}`", ""] + _table(a, driven)
    bad = sum(a["ratios_below_1"] for a in agg.values())
    if bad:
        md += ["", f"**{bad} plans are shorter than their reference**: a defect of the reference, not a win; see the lines."]
    files = [out_dir / "report.md", out_dir / "report.json", out_dir / "report.png"]
    files[0].write_text("\n".join(md) + "\n")
    files[1].write_text(json.dumps({"settings": agg, "problem_sets": per_set, "meta": meta}, indent=1) + "\n")
    by = _by_setting(lines)
    metrics = {"length / shortest": {s: [r for r in map(_ratio, ls) if r is not None] for s, ls in by.items()},
               "plan time [s]": {s: [ln["plan"]["time_s"] for ln in ls if (ln.get("plan") or {}).get("time_s") is not None]
                                 for s, ls in by.items()}}
    if driven:
        metrics["reach time [s]"] = {s: [ln["sim"]["reach_time_s"] for ln in ls if (ln.get("sim") or {}).get("reach_time_s") is not None]
                                     for s, ls in by.items()}
    sweep_png(files[2], metrics, title=str(meta.get("sweep", "")))
    files += _ompl_logs(lines, out_dir / "ompl_logs")
    return files, "\n".join(md)


def _by_setting(lines: list[dict]) -> dict[str, list[dict]]:
    by: dict[str, list[dict]] = defaultdict(list)
    for ln in lines:
        by[ln["trial"]["setting"]].append(ln)
    return dict(sorted(by.items()))
