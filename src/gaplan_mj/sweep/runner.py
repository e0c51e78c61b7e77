"""Running a sweep: check every trial's scenario first, skip what a resumed output has,
append each line as it comes, and keep everything finished when interrupted.

The output folder holds ``trials.jsonl`` (one line per finished trial, appended whole
and flushed, so a kill leaves at most one torn last line, which a resume drops) and
``sweep.json`` (what was asked and how far it got).
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass
from pathlib import Path

from ..exceptions import ConfigError
from .engines import Engine
from .spec import SweepSpec, Trial
from .trial import TrialOptions, scenario_of

TRIALS = "trials.jsonl"
META = "sweep.json"


@dataclass
class SweepOutcome:
    total: int
    skipped: int
    ran: int
    interrupted: bool
    wall_s: float
    out_dir: Path
    statuses: dict


def read_lines(path: Path, *, repair: bool = False) -> list[dict]:
    """The finished lines of a ``trials.jsonl``. A torn last line (a kill mid-write) is
    left out, and with ``repair`` cut from the file, so appending starts clean."""
    if not path.is_file():
        return []
    data = path.read_bytes()
    good_end = data.rfind(b"\n") + 1
    lines = []
    for k, raw in enumerate(data[:good_end].splitlines(), start=1):
        if not raw.strip():
            continue
        try:
            lines.append(json.loads(raw))
        except json.JSONDecodeError:
            raise ConfigError(f"{path}: line {k}: not a JSON line; is this a sweep's {TRIALS}?") from None
    if repair and good_end < len(data):
        with path.open("r+b") as f:
            f.truncate(good_end)
    return lines


def check_trials(spec: SweepSpec) -> None:
    """Parse the scenario of every (case, setting) once, before anything runs: a typo in
    one override is exit 2 now, not a thousand ``bad_input`` lines later."""
    seen = set()
    for t in spec.trials():
        k = (t.case.name, t.setting.name)
        if k in seen:
            continue
        seen.add(k)
        try:
            scenario_of(t)
        except ConfigError as exc:
            raise ConfigError(f"{spec.path}: setting {t.setting.name!r} on {t.case.name}: {exc}") from None


def _meta(spec: SweepSpec, engine: Engine, total: int, done: int, state: str) -> dict:
    return {"schema": 1, "sweep": spec.name, "file": str(spec.path), "state": state, "trials": total, "finished": done,
            "engine": engine.name, "workers": engine.workers, "sim": spec.sim, "seeds": list(spec.seeds),
            "settings": {s.name: list(spec.common + s.overrides) for s in spec.settings},
            "cases": [c.name for c in spec.cases], "problem_sets": spec.problem_counts,
            "updated": time.strftime("%Y-%m-%dT%H:%M:%S")}


def run_sweep(spec: SweepSpec, engine: Engine, out_dir: Path, *, resume: bool = False, quiet: bool = False) -> SweepOutcome:
    """Run every trial of ``spec`` not already in ``out_dir`` (with ``resume``)."""
    from tqdm import tqdm

    out_dir = Path(out_dir)
    path = out_dir / TRIALS
    if path.is_file() and path.stat().st_size and not resume:
        raise ConfigError(f"{path}: already holds a sweep's lines; pass --resume to finish it, or another --out")
    check_trials(spec)
    out_dir.mkdir(parents=True, exist_ok=True)
    trials = spec.trials()
    done = {ln.get("trial", {}).get("id") for ln in read_lines(path, repair=True)}
    todo: list[Trial] = [t for t in trials if t.id not in done]
    skipped = len(trials) - len(todo)
    opts = TrialOptions(sim=spec.sim, rrd_dir=out_dir / "rrd" if spec.keep_rrd else None, keep_paths=spec.keep_paths,
                        reference=spec.reference)
    if opts.rrd_dir is not None:
        opts.rrd_dir.mkdir(exist_ok=True)
    (out_dir / META).write_text(json.dumps(_meta(spec, engine, len(trials), skipped, "running"), indent=1) + "\n")
    statuses: dict = {}
    ran = 0
    interrupted = False
    t0 = time.perf_counter()
    bar = tqdm(total=len(trials), initial=skipped, unit="trial", desc=spec.name, disable=quiet, smoothing=0.1)
    try:
        with path.open("a") as f:
            for line in engine.run(todo, opts):
                f.write(json.dumps(line, sort_keys=True) + "\n")  # one write: a whole line or none
                f.flush()
                ran += 1
                statuses[line.get("status")] = statuses.get(line.get("status"), 0) + 1
                bar.update(1)
                bar.set_postfix({k: v for k, v in sorted(statuses.items(), key=str)}, refresh=False)
    except KeyboardInterrupt:
        interrupted = True
    finally:
        engine.close()
        bar.close()
    state = "interrupted" if interrupted else "finished"
    (out_dir / META).write_text(json.dumps(_meta(spec, engine, len(trials), skipped + ran, state), indent=1) + "\n")
    return SweepOutcome(len(trials), skipped, ran, interrupted, time.perf_counter() - t0, out_dir, statuses)
