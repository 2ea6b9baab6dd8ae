#!/usr/bin/env python3
"""deformservo sweep: one experiment over many sampled variations, with success statistics.

  deformservo sweep SWEEP.yaml [--out DIR] [-j N] [--set KEY=VALUE]... [--backend local|dask]
                    [--scheduler ADDRESS] [--force] [--report-only] [--multiprocess]

Each run is `deformservo run BASE --set ... --out DIR/runs/rNNNNN` (with --multiprocess, on the
four processes, each run on an LCM port of its own): an ordinary experiment whose
DIR/runs/rNNNNN/experiment.yaml reproduces it alone. The sweep file's format: docs/sweeps.md.
Exit status: 0 when the sweep ran (whatever the success rate), 2 for bad input, 1 when runs
could not be started or the outputs not written, 130 when interrupted (finished runs are kept
and a second call continues where it stopped).
"""

import argparse
import concurrent.futures
import csv
import json
import math
import os
import random
import re
import shutil
import signal
import statistics
import subprocess
import sys
import threading
import time
from pathlib import Path

import yaml

EXIT_BAD_INPUT = 2
EXIT_FAILED = 1
SUMMARY_FIELDS = ["converged", "settle_time_s", "initial_error_norm", "final_error_norm",
                  "jacobian_rel_error", "flow_rms", "flow_roughness", "max_ee_speed",
                  "saturated_ticks", "rank_deficient_ticks", "oracle_samples",
                  "oracle_condition_min", "rank_loss_samples", "rank_loss_plant_singular",
                  "ticks", "init_ticks",
                  "wall_time_s"]
DISTRIBUTIONS = ("uniform", "log_uniform", "normal", "integer", "choice", "sphere")


class Loader(yaml.SafeLoader):
    """YAML as yaml-cpp reads it: 1e5 and 5.0e4 are numbers (PyYAML's YAML 1.1 resolver would
    make them strings)."""


Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"""^(?:[-+]?(?:[0-9][0-9_]*)\.[0-9_]*(?:[eE][-+]?[0-9]+)?
                    |[-+]?(?:[0-9][0-9_]*)(?:[eE][-+]?[0-9]+)
                    |\.[0-9_]+(?:[eE][-+]?[0-9]+)?
                    |[-+]?\.(?:inf|Inf|INF)
                    |\.(?:nan|NaN|NAN))$""", re.X),
    list("-+0123456789."))


def load_yaml(stream):
    return yaml.load(stream, Loader=Loader)  # noqa: S506 (a SafeLoader)


class SweepError(Exception):
    """Bad input: printed as `file:line: key: what` (exit 2)."""

    def __init__(self, file, line, key, what):
        where = f"{file}:{line}" if line else str(file)
        super().__init__(f"{where}: {key}: {what}" if key else f"{where}: {what}")


# ---- The sweep file: strict, with the line of every key ---------------------------------------

class Node:
    """A YAML node with its line, read strictly (duplicate keys are errors)."""

    def __init__(self, node, file, path):
        self.node, self.file, self.path = node, file, path
        self.line = node.start_mark.line + 1
        self.key_line = self.line  # the line of the key that holds it (set by items())

    def error(self, what, key=None):
        return SweepError(self.file, self.key_line, key if key is not None else self.path, what)

    def value(self):
        return Loader("").construct_object(self.node, deep=True)

    def items(self):
        if not isinstance(self.node, yaml.MappingNode):
            raise self.error(f"expected a map, got {self.value()!r}")
        seen = {}
        for k, v in self.node.value:
            if not isinstance(k, yaml.ScalarNode):
                raise SweepError(self.file, k.start_mark.line + 1, self.path,
                                 "keys must be plain names, not sequences or maps")
            name = k.value
            if name in seen:
                raise SweepError(self.file, k.start_mark.line + 1, self.child(name),
                                 f"duplicate key (first on line {seen[name]})")
            seen[name] = k.start_mark.line + 1
            child = Node(v, self.file, self.child(name))
            child.key_line = seen[name]
            yield name, child

    def child(self, name):
        return f"{self.path}.{name}" if self.path else name


def number(node, lo=-math.inf, hi=math.inf, integer=False):
    v = node.value()
    ok = isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
    if integer:
        ok = ok and float(v).is_integer()
    if not ok or not lo <= v <= hi:
        kind = "an integer" if integer else "a number"
        raise node.error(f"expected {kind} in [{lo}, {hi}], got {v!r}")
    return int(v) if integer else float(v)


def is_number(v):
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def is_vector(v):
    return isinstance(v, list) and v and all(is_number(x) for x in v)


class Distribution:
    """One random key: a draw per sample, optionally relative to the key's base value."""

    def __init__(self, key, node):
        self.key, self.line, self.relative = key, node.line, None
        spec = dict(node.items())
        rel = spec.pop("relative", None)
        if rel is not None:
            self.relative = rel.value()
            if self.relative not in ("add", "scale"):
                raise rel.error(f"expected add or scale, got {self.relative!r}")
        if len(spec) != 1 or next(iter(spec)) not in DISTRIBUTIONS:
            raise node.error("expected exactly one of " + ", ".join(DISTRIBUTIONS) +
                             " (and optionally relative: add|scale), got " +
                             (", ".join(spec) or "nothing"))
        (self.kind, arg), = spec.items()
        v = arg.value()
        if self.kind == "choice":
            if not isinstance(v, list) or not v:
                raise arg.error("expected a non-empty list of values")
            self.values = v
            return
        if self.kind == "sphere":  # a 3-vector: uniform direction, norm uniform in [lo, hi]
            if not (is_vector(v) and len(v) == 2 and 0 <= v[0] <= v[1]):
                raise arg.error(f"expected [norm_min, norm_max] with 0 <= min <= max, got {v!r}")
            self.lo, self.hi = float(v[0]), float(v[1])
            return
        if not (isinstance(v, list) and len(v) == 2):
            raise arg.error(f"expected [{'mean, sd' if self.kind == 'normal' else 'lo, hi'}], "
                            f"got {v!r}")
        a, b = v
        if is_number(a) and is_number(b):
            self.lo, self.hi, self.size = float(a), float(b), None
        elif is_vector(a) and is_vector(b) and len(a) == len(b):
            self.lo, self.hi, self.size = [float(x) for x in a], [float(x) for x in b], len(a)
        else:
            raise arg.error(f"expected two numbers or two vectors of one size, got {v!r}")
        los = self.lo if self.size else [self.lo]
        his = self.hi if self.size else [self.hi]
        for lo, hi in zip(los, his):
            if self.kind == "normal" and hi < 0:
                raise arg.error(f"the standard deviation must be >= 0, got {hi}")
            if self.kind != "normal" and lo > hi:
                raise arg.error(f"lo must not exceed hi, got [{lo}, {hi}]")
            if self.kind == "log_uniform" and lo <= 0:
                raise arg.error(f"log_uniform needs lo > 0, got {lo}")
            if self.kind == "integer" and not (float(lo).is_integer() and float(hi).is_integer()):
                raise arg.error(f"integer bounds must be whole numbers, got [{lo}, {hi}]")

    def _scalar(self, rng, lo, hi):
        if self.kind == "uniform":
            return rng.uniform(lo, hi)
        if self.kind == "log_uniform":
            return math.exp(rng.uniform(math.log(lo), math.log(hi)))
        if self.kind == "normal":
            return rng.gauss(lo, hi)
        return rng.randint(int(lo), int(hi))  # integer

    def draw(self, rng, base):
        if self.kind == "choice":
            v = rng.choice(self.values)
        elif self.kind == "sphere":
            d = [rng.gauss(0.0, 1.0) for _ in range(3)]
            n = math.sqrt(sum(x * x for x in d)) or 1.0
            r = rng.uniform(self.lo, self.hi)
            v = [r * x / n for x in d]
        elif self.size:
            v = [self._scalar(rng, lo, hi) for lo, hi in zip(self.lo, self.hi)]
        else:
            v = self._scalar(rng, self.lo, self.hi)
        if self.relative:
            v = combine(v, base, self.relative)
        return v


def combine(v, base, how):
    op = (lambda a, b: a + b) if how == "add" else (lambda a, b: a * b)
    if isinstance(base, list) and isinstance(v, list):
        return [op(a, b) for a, b in zip(v, base)]
    if isinstance(base, list):
        return [op(v, b) for b in base]
    return op(v, base)


def get_path(doc, key):
    """The value at a dotted path (numbers index lists), or KeyError."""
    cur = doc
    for part in key.split("."):
        if isinstance(cur, list) and part.isdigit() and int(part) < len(cur):
            cur = cur[int(part)]
        elif isinstance(cur, dict) and part in cur:
            cur = cur[part]
        else:
            raise KeyError(key)
    return cur


def set_path(doc, key, value):
    parts = key.split(".")
    cur = doc
    for part in parts[:-1]:
        if isinstance(cur, list) and part.isdigit():
            cur = cur[int(part)]
        else:
            cur = cur.setdefault(part, {})
    if isinstance(cur, list) and parts[-1].isdigit():
        cur[int(parts[-1])] = value
    else:
        cur[parts[-1]] = value


def yaml_value(v):
    """VALUE of a --set KEY=VALUE: flow-style YAML, numbers in full precision."""
    return json.dumps(v)


class Sweep:
    def __init__(self, path, cli_sets):
        self.file = Path(path)
        try:
            text = self.file.read_text(encoding="utf-8")
        except OSError as e:
            raise SweepError(path, 0, None, f"cannot read the sweep file: {e.strerror}")
        try:
            docs = list(yaml.compose_all(text, Loader=Loader))
        except yaml.YAMLError as e:
            line = e.problem_mark.line + 1 if getattr(e, "problem_mark", None) else 0
            raise SweepError(path, line, None, f"YAML syntax error: {e}")
        if len(docs) != 1 or docs[0] is None:
            raise SweepError(path, 0, None, f"expected one YAML document, got {len(docs)}")
        root = Node(docs[0], str(self.file), "")
        keys = dict(root.items())
        allowed = {"name", "description", "base", "seed", "samples", "set", "grid", "random"}
        for k, n in keys.items():
            if k not in allowed:
                raise SweepError(self.file, n.key_line, k,
                                 "unknown key (expected one of " + ", ".join(sorted(allowed)) + ")")
        for k in ("name", "base", "samples"):
            if k not in keys:
                raise root.error("missing required key", k)
        self.name = keys["name"].value()
        if not isinstance(self.name, str) or not re.fullmatch(r"[A-Za-z0-9_.-]+", self.name):
            raise keys["name"].error("expected letters, digits, '_', '-' or '.'")
        self.description = keys["description"].value() if "description" in keys else ""
        base = keys["base"].value()
        if not isinstance(base, str):
            raise keys["base"].error("expected the path of an experiment file")
        self.base = (self.file.parent / base).resolve()
        if not self.base.is_file():
            raise keys["base"].error(f"no such experiment file: {self.base} (paths are "
                                     "relative to the sweep file)")
        self.seed = number(keys["seed"], 0, 2**63, True) if "seed" in keys else 1
        self.samples = number(keys["samples"], 1, 1e6, True)
        self.lines = {}
        self.fixed = []  # [(key, value)]
        if "set" in keys:
            for k, n in keys["set"].items():
                self.fixed.append((k, n.value()))
                self.lines[k] = n.key_line
        for a in cli_sets:
            k, eq, v = a.partition("=")
            if not eq or not k:
                raise SweepError("<--set>", 0, a, "expected KEY=VALUE")
            self.fixed = [(fk, fv) for fk, fv in self.fixed if fk != k]  # the command line wins
            try:
                self.fixed.append((k, load_yaml(v)))
            except yaml.YAMLError as e:
                raise SweepError("<--set>", 0, k, f"the value is not valid YAML: {e}")
        self.grid = []  # [(key, [values])]
        if "grid" in keys:
            for k, n in keys["grid"].items():
                v = n.value()
                if not isinstance(v, list) or not v:
                    raise n.error("expected a non-empty list of values")
                self.grid.append((k, v))
                self.lines[k] = n.key_line
        self.random = []
        if "random" in keys:
            for k, n in keys["random"].items():
                self.random.append(Distribution(k, n))
                self.lines[k] = n.key_line
        all_keys = [k for k, _ in self.fixed] + [k for k, _ in self.grid] + \
                   [d.key for d in self.random]
        for k in all_keys:
            if all_keys.count(k) > 1:
                raise SweepError(self.file, self.lines.get(k, 0), k,
                                 "set by more than one of set, grid, random")
            if k in ("name", "compare") or k.startswith("compare."):
                raise SweepError(self.file, self.lines.get(k, 0), k, "a sweep cannot set it")
        with open(self.base, encoding="utf-8") as f:
            self.base_doc = load_yaml(f)
        if not isinstance(self.base_doc, dict) or "scene" not in self.base_doc:
            raise keys["base"].error(f"{self.base} is not an experiment file")
        if "compare" in self.base_doc:
            raise keys["base"].error(f"{self.base} is a comparison; a sweep's base is one "
                                     "experiment (sweep its members' keys with grid)")
        self.scene_doc = None
        self.bases = {d.key: self.base_value(d.key) for d in self.random if d.relative}

    def scene(self):
        if self.scene_doc is None:
            scene = (self.base.parent / str(self.base_doc["scene"])).resolve()
            with open(scene, encoding="utf-8") as f:
                self.scene_doc = load_yaml(f)
        return self.scene_doc

    def base_value(self, key):
        """The value a relative distribution starts from: the base experiment's (after `set`),
        else for camera.* and scene_set.* the scene file's."""
        doc = json.loads(json.dumps(self.base_doc))
        for k, v in self.fixed:
            if not k.startswith("scene_set."):
                set_path(doc, k, v)
        try:
            if key.startswith("scene_set."):
                return get_path(self.scene(), key[len("scene_set."):])
            return get_path(doc, key)
        except KeyError:
            pass
        if key.startswith("camera."):
            try:
                return get_path(self.scene(), key)
            except KeyError:
                pass
        raise SweepError(self.file, self.lines.get(key, 0), key,
                         "relative needs a base value, and neither the experiment nor its scene "
                         "has this key")

    def cells(self):
        """The grid's combinations, in file order (one empty cell without a grid)."""
        out = [[]]
        for k, values in self.grid:
            out = [c + [(k, v)] for c in out for v in values]
        return out

    def sample(self, j):
        """Sample j's random values: the same for every grid cell, independent of the others."""
        rng = random.Random(f"deformservo-sweep/{self.seed}/{j}")
        return [(d.key, d.draw(rng, self.bases.get(d.key))) for d in self.random]

    def plan(self):
        runs = []
        for c, cell in enumerate(self.cells()):
            for j in range(self.samples):
                values = cell + self.sample(j)
                runs.append({"run": f"r{len(runs):05d}", "cell": c, "sample": j,
                             "group": ", ".join(f"{k}={short(v)}" for k, v in cell) or "all",
                             "grid": dict(cell), "values": dict(values),
                             "overrides": self.overrides(values)})
        return runs

    def overrides(self, values):
        scene_set = list(self.base_doc.get("scene_set") or [])
        out = []
        for k, v in self.fixed + values:
            if k.startswith("scene_set."):
                scene_set.append(f"{k[len('scene_set.'):]}={yaml_value(v)}")
            else:
                out.append(f"{k}={yaml_value(v)}")
        if scene_set:
            out.append(f"scene_set={yaml_value(scene_set)}")
        return out


def short(v):
    return json.dumps(v) if not isinstance(v, str) else v


# ---- Running ---------------------------------------------------------------------------------

def run_one(deformservo, base, run, out_dir, run_flags=()):
    """Runs one experiment (on this machine or a worker); returns its record. run_flags: more
    flags for `deformservo run` (--multiprocess)."""
    d = Path(out_dir) / "runs" / run["run"]
    d.mkdir(parents=True, exist_ok=True)
    marker = d / "sweep_run.json"
    if marker.exists():
        marker.unlink()
    # --force: the sweep owns its run directories (an interrupted run left its outputs there).
    cmd = [deformservo, "run", str(base), "--out", str(d), "--quiet", "--force", *run_flags]
    for o in run["overrides"]:
        cmd += ["--set", o]
    t0 = time.monotonic()
    with open(d / "run.txt", "w", encoding="utf-8") as log:
        code = subprocess.run(cmd, stdout=log, stderr=subprocess.STDOUT).returncode
    if code < 0 or code == 130:  # killed (an interrupted sweep): not a result, run it again
        return None
    rec = {"overrides": run["overrides"], "run_flags": list(run_flags), "exit": code,
           "process_s": time.monotonic() - t0}
    marker.write_text(json.dumps(rec) + "\n", encoding="utf-8")
    return run["run"], rec


def finished(out, run, run_flags=()):
    """The record of a run done by an earlier call with the same overrides, or None."""
    marker = Path(out) / "runs" / run["run"] / "sweep_run.json"
    try:
        rec = json.loads(marker.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    if rec.get("overrides") != run["overrides"]:
        raise SweepError(marker, 0, None, "this run directory holds a run of another sweep "
                         "(different overrides); use another --out or --force")
    if rec.get("run_flags", []) != list(run_flags):
        raise SweepError(marker, 0, None, f"this run ran with {rec.get('run_flags', [])}, this "
                         f"sweep runs with {list(run_flags)} (--multiprocess): use another "
                         "--out or --force")
    return rec


class Progress:
    def __init__(self, name, total, done):
        self.name, self.total, self.start_done, self.t0 = name, total, done, time.monotonic()
        self.done, self.ok, self.failed, self.invalid = done, 0, 0, 0
        self.tty = sys.stderr.isatty()

    def add(self, status):
        self.done += 1
        self.count(status)
        self.show()

    def count(self, status):
        self.ok += status == "converged"
        self.failed += status == "failed"
        self.invalid += status == "invalid"

    def show(self):
        el = time.monotonic() - self.t0
        new = self.done - self.start_done
        left = self.total - self.done
        eta = f"{el / new * left:.0f} s" if new else "-"
        rate = 100.0 * self.ok / self.done if self.done else 0.0
        line = (f"{self.name}: {self.done}/{self.total} runs, {self.ok} converged ({rate:.0f} %), "
                f"{self.failed} failed, {self.invalid} invalid; {el:.0f} s, ETA {eta}")
        print(("\r" + line + "   ") if self.tty else line, end="" if self.tty else "\n",
              file=sys.stderr, flush=True)


def status_of(rec, summary):
    if rec["exit"] == EXIT_BAD_INPUT or summary is None:
        return "invalid"
    return "converged" if summary.get("converged") is True and rec["exit"] == 0 else "failed"


def read_summary(out, run):
    try:
        return json.loads((Path(out) / "runs" / run["run"] / "summary.json").read_text())
    except (OSError, ValueError):
        return None


def execute(sweep, runs, args):
    """Runs what is not done yet; returns {run id: record}."""
    records, todo = {}, []
    for r in runs:
        rec = finished(args.out, r, args.run_flags)
        if rec is None:
            todo.append(r)
        else:
            records[r["run"]] = rec
    progress = Progress(sweep.name, len(runs), len(records))
    for r in runs:
        if r["run"] in records:
            progress.count(status_of(records[r["run"]], read_summary(args.out, r)))
    print(f"{sweep.name}: {len(runs)} runs ({len(sweep.cells())} group(s) x {sweep.samples} "
          f"samples), {len(records)} already done, {len(todo)} to run on {args.backend} "
          f"with {args.jobs} at a time", file=sys.stderr, flush=True)
    by_id = {r["run"]: r for r in runs}

    def done(run_id, rec):
        records[run_id] = rec
        progress.add(status_of(rec, read_summary(args.out, by_id[run_id])))

    if not todo:
        return records
    if args.backend == "local":
        stop = threading.Event()
        with concurrent.futures.ThreadPoolExecutor(max_workers=args.jobs) as pool:
            futures = [pool.submit(lambda r=r: None if stop.is_set() else
                                   run_one(args.deformservo, sweep.base, r, args.out,
                                           args.run_flags))
                       for r in todo]
            try:
                for f in concurrent.futures.as_completed(futures):
                    res = f.result()
                    if res:
                        done(*res)
            except KeyboardInterrupt:
                stop.set()
                for f in futures:
                    f.cancel()
                raise
    else:
        from distributed import Client, LocalCluster, as_completed  # noqa: PLC0415
        cluster = None
        if args.scheduler:
            client = Client(args.scheduler)
        else:
            cluster = LocalCluster(n_workers=args.jobs, threads_per_worker=1, processes=True,
                                   dashboard_address=None)
            client = Client(cluster)
        try:
            # Workers import run_one from this file (shipped to each); the binary, the base
            # experiment and --out must be at the same paths on every worker (shared storage).
            client.upload_file(__file__)
            futures = [client.submit(run_one, args.deformservo, str(sweep.base), r,
                                     str(Path(args.out).resolve()), args.run_flags,
                                     key=f"{sweep.name}-{r['run']}", pure=False)
                       for r in todo]
            for f in as_completed(futures):
                res = f.result()
                if res:
                    done(*res)
        finally:
            client.close()
            if cluster is not None:
                cluster.close()
    if progress.tty:
        print(file=sys.stderr)
    return records


# ---- Outputs ---------------------------------------------------------------------------------

def wilson(k, n, z=1.959963984540054):
    """95 % Wilson score interval of a binomial proportion."""
    if n == 0:
        return (float("nan"), float("nan"))
    p = k / n
    d = 1 + z * z / n
    c = (p + z * z / (2 * n)) / d
    h = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / d
    return (max(0.0, c - h), min(1.0, c + h))


def quantile(values, q):
    v = sorted(x for x in values if x is not None and math.isfinite(x))
    if not v:
        return None
    return statistics.quantiles(v, n=100, method="inclusive")[int(q * 100) - 1] if len(v) > 1 \
        else v[0]


def median(values):
    v = [x for x in values if x is not None and math.isfinite(x)]
    return statistics.median(v) if v else None


def flat(value):
    if isinstance(value, list):
        return json.dumps(value)
    return value


def scalar_of(value):
    """A number to plot a swept value against: itself, or a vector's norm."""
    if is_number(value):
        return float(value)
    if is_vector(value):
        return math.sqrt(sum(x * x for x in value))
    return None


def write_outputs(sweep, runs, records, args):
    out = Path(args.out)
    rows = []
    for r in runs:
        rec = records.get(r["run"])
        if rec is None:
            continue
        s = read_summary(out, r)
        row = {"run": r["run"], "group": r["group"], "sample": r["sample"],
               "status": status_of(rec, s), "exit": rec["exit"],
               "process_s": rec["process_s"]}
        for k, v in r["values"].items():
            row[k] = v
        for k in SUMMARY_FIELDS:
            row[k] = s.get(k) if s else None
        if s is None:
            txt = out / "runs" / r["run"] / "run.txt"
            row["error"] = txt.read_text(errors="replace").strip().splitlines()[-1:] \
                if txt.exists() else []
        rows.append(row)
    keys = list(rows[0].keys()) if rows else []
    for row in rows:
        keys += [k for k in row if k not in keys]
    (out / "runs.json").write_text(json.dumps(rows, indent=1) + "\n", encoding="utf-8")
    with open(out / "runs.csv", "w", newline="", encoding="utf-8") as f:
        w = csv.DictWriter(f, fieldnames=keys)
        w.writeheader()
        for row in rows:
            w.writerow({k: flat(row.get(k)) for k in keys})

    groups = []
    for name in dict.fromkeys(r["group"] for r in runs):
        g = [row for row in rows if row["group"] == name]
        valid = [row for row in g if row["status"] != "invalid"]
        ok = [row for row in valid if row["status"] == "converged"]
        lo, hi = wilson(len(ok), len(valid))
        groups.append({
            "group": name, "runs": len(g), "invalid": len(g) - len(valid), "converged": len(ok),
            "success_rate": len(ok) / len(valid) if valid else None, "ci95_low": lo,
            "ci95_high": hi,
            "settle_median_s": median(row["settle_time_s"] for row in ok),
            "settle_p90_s": quantile((row["settle_time_s"] for row in ok), 0.9),
            "final_error_median": median(row["final_error_norm"] for row in valid),
            "jacobian_rel_error_median": median(row["jacobian_rel_error"] for row in valid),
            "saturated_ticks_median": median(row["saturated_ticks"] for row in valid),
            "rank_deficient_ticks_median": median(row["rank_deficient_ticks"] for row in valid),
            **failure_causes(valid),
            "wall_median_s": median(row["process_s"] for row in g)})
    with open(out / "groups.csv", "w", newline="", encoding="utf-8") as f:
        w = csv.DictWriter(f, fieldnames=list(groups[0].keys()) if groups else ["group"])
        w.writeheader()
        w.writerows(groups)
    table = groups_markdown(groups)
    (out / "groups.md").write_text(table, encoding="utf-8")
    plots = plot(sweep, rows, groups, out)
    report(sweep, rows, groups, table, plots, out, args)
    return groups


def failure_causes(valid):
    """The failed runs by what the oracle says of their rank loss: J-hat deficient where the
    plant was too (a singular configuration), J-hat deficient only where the plant was not (the
    estimate drifted), or neither at an oracle sample (other; also runs without an oracle)."""
    failed = [row for row in valid if row["status"] == "failed"]
    singular = sum(1 for row in failed if (row.get("rank_loss_plant_singular") or 0) > 0)
    drift = sum(1 for row in failed if (row.get("rank_loss_plant_singular") or 0) == 0
                and (row.get("rank_loss_samples") or 0) > 0)
    return {"failed_singular_plant": singular, "failed_drift": drift,
            "failed_other": len(failed) - singular - drift}


def fmt(v, digits=3):
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "-"
    if isinstance(v, float):
        return f"{v:.{digits}g}"
    return str(v)


def groups_markdown(groups):
    head = ("| group | runs | converged | success (95 % CI) | settle median / p90 s | "
            "final error median | J-hat error median | saturated ticks | rank-deficient ticks "
            "| failed: singular plant / drift / other | wall s |\n"
            "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |\n")
    lines = []
    for g in groups:
        rate = "-" if g["success_rate"] is None else \
            f"{100 * g['success_rate']:.0f} % ({100 * g['ci95_low']:.0f}-{100 * g['ci95_high']:.0f})"
        invalid = f" ({g['invalid']} invalid)" if g["invalid"] else ""
        lines.append(f"| {g['group']} | {g['runs']}{invalid} | {g['converged']} | {rate} | "
                     f"{fmt(g['settle_median_s'])} / {fmt(g['settle_p90_s'])} | "
                     f"{fmt(g['final_error_median'])} | {fmt(g['jacobian_rel_error_median'])} | "
                     f"{fmt(g['saturated_ticks_median'])} | "
                     f"{fmt(g['rank_deficient_ticks_median'])} | {g['failed_singular_plant']} / "
                     f"{g['failed_drift']} / {g['failed_other']} | {fmt(g['wall_median_s'])} |")
    return head + "\n".join(lines) + "\n"


def plot(sweep, rows, groups, out):
    try:
        import matplotlib  # noqa: PLC0415
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt  # noqa: PLC0415
    except ImportError:
        print(f"{sweep.name}: no matplotlib, no plots", file=sys.stderr)
        return []
    made = []
    names = [g["group"] for g in groups]

    def save(fig, ax, xlabel, ylabel, title, file):
        """A percentage plot's axes, legend and file."""
        ax.set_xlabel(xlabel)
        ax.set_ylabel(ylabel)
        ax.set_ylim(-5, 105)
        ax.grid(alpha=0.3)
        if len(names) > 1:
            ax.legend(fontsize=7)
        ax.set_title(f"{sweep.name}: {title}")
        fig.tight_layout()
        fig.savefig(out / file, dpi=110)
        plt.close(fig)
        made.append(file)

    def rate_against(xkey, xlabel, file):
        fig, ax = plt.subplots(figsize=(7, 4.2))
        for name in names:
            pts = [(scalar_of(row.get(xkey)), row["status"] == "converged") for row in rows
                   if row["group"] == name and row["status"] != "invalid"
                   and scalar_of(row.get(xkey)) is not None]
            if not pts:
                continue
            pts.sort()
            nb = max(1, min(8, len(pts) // 8))
            xs, ys = [], []
            for b in range(nb):
                chunk = pts[b * len(pts) // nb:(b + 1) * len(pts) // nb]
                if chunk:
                    xs.append(statistics.mean(p[0] for p in chunk))
                    ys.append(100.0 * sum(p[1] for p in chunk) / len(chunk))
            ax.plot(xs, ys, "o-", label=name)
        save(fig, ax, xlabel, "success rate (%)", f"success rate against {xlabel}", file)

    rate_against("initial_error_norm", "initial error ||Delta y(0)||", "success_vs_initial_error.png")
    for d in sweep.random:
        if any(scalar_of(row.get(d.key)) is not None for row in rows):
            label = d.key + (" (norm)" if d.kind == "sphere" or getattr(d, "size", None) else "")
            rate_against(d.key, label, f"success_vs_{re.sub(r'[^A-Za-z0-9]+', '_', d.key)}.png")

    fig, ax = plt.subplots(figsize=(7, 4.2))
    for name in names:
        g = [row for row in rows if row["group"] == name and row["status"] != "invalid"]
        t = sorted(row["settle_time_s"] for row in g if row["status"] == "converged")
        if g:
            ax.step([0.0] + t, [0.0] + [100.0 * (i + 1) / len(g) for i in range(len(t))],
                    where="post", label=name)
    save(fig, ax, "settle time (s, from the servo's start)", "runs settled (% of the group)",
         "settle time CDF", "settle_cdf.png")

    data = [[row["jacobian_rel_error"] for row in rows if row["group"] == name
             and row["status"] != "invalid" and row.get("jacobian_rel_error") is not None]
            for name in names]
    if any(data):
        fig, ax = plt.subplots(figsize=(7, 4.2))
        ax.boxplot([d if d else [float("nan")] for d in data], labels=names, vert=False)
        ax.set_xscale("log")
        ax.set_xlabel("J-hat error against the oracle, ||J-hat - J|| / ||J|| (run mean)")
        ax.tick_params(axis="y", labelsize=7)
        ax.set_title(f"{sweep.name}: Jacobian estimate error")
        fig.tight_layout()
        fig.savefig(out / "jacobian_error.png", dpi=110)
        plt.close(fig)
        made.append("jacobian_error.png")
    return made


def report(sweep, rows, groups, table, plots, out, args):
    failed = [row for row in rows if row["status"] == "failed"]
    invalid = [row for row in rows if row["status"] == "invalid"]
    lines = [f"# Sweep {sweep.name}", "", sweep.description, "",
             f"Base experiment `{sweep.base}`, {sweep.samples} samples per group "
             f"(seed {sweep.seed}), {len(rows)} runs.", "",
             "Command: `deformservo sweep " + " ".join(args.argv) + "`", "",
             "Success: the run converged below the experiment's small_val. Intervals: 95 % "
             "Wilson score. Settle times over the converged runs.", "", table,
             "Files: [runs.csv](runs.csv), [runs.json](runs.json), [groups.csv](groups.csv); "
             "each run in `runs/<run>/` (its `experiment.yaml` reproduces it alone).", ""]
    for p in plots:
        lines += [f"![{p}]({p})", ""]
    if failed:
        lines += ["## Runs that did not converge", "",
                  "| run | group | final error | initial error | swept values |",
                  "| --- | --- | --- | --- | --- |"]
        for row in failed[:30]:
            vals = ", ".join(f"{d.key}={fmt(scalar_of(row.get(d.key)))}" for d in sweep.random)
            lines.append(f"| {row['run']} | {row['group']} | {fmt(row['final_error_norm'])} | "
                         f"{fmt(row['initial_error_norm'])} | {vals} |")
        if len(failed) > 30:
            lines.append(f"\n... and {len(failed) - 30} more (runs.csv).")
        lines.append("")
    if invalid:
        lines += ["## Invalid runs (bad input for deformservo run)", ""]
        for row in invalid[:10]:
            lines.append(f"- {row['run']}: {' '.join(row.get('error') or [])}")
        lines.append("")
    (out / "report.md").write_text("\n".join(lines), encoding="utf-8")


# ---- Main ------------------------------------------------------------------------------------

def main(argv):
    ap = argparse.ArgumentParser(prog="deformservo sweep",
                                 description="Runs an experiment over sampled variations.")
    ap.add_argument("sweep", help="the sweep file (docs/sweeps.md)")
    ap.add_argument("--out", help="output directory (default: results/sweeps/<name>)")
    ap.add_argument("-j", "--jobs", type=int, default=os.cpu_count() or 1,
                    help="runs at a time (local) or local workers (dask without --scheduler)")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="a fixed override of the base experiment for every run")
    ap.add_argument("--backend", choices=["local", "dask"], default="local")
    ap.add_argument("--scheduler", help="dask: address of a running scheduler "
                    "(tcp://host:8786); without it a local cluster of -j workers")
    ap.add_argument("--force", action="store_true",
                    help="discard the runs of another sweep in --out")
    ap.add_argument("--report-only", action="store_true",
                    help="write the tables, plots and report from the finished runs only")
    ap.add_argument("--multiprocess", action="store_true",
                    help="each run on the four LCM processes (deformservo run --multiprocess), "
                    "on a port of its own: runs at once do not hear each other")
    ap.add_argument("--deformservo", default=shutil.which("deformservo") or "deformservo",
                    help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    args.run_flags = ["--multiprocess"] if args.multiprocess else []
    args.argv = [a for a in argv if a != "--deformservo" and a != args.deformservo]
    if args.jobs < 1:
        ap.error("-j must be at least 1")
    if args.scheduler and args.backend != "dask":
        ap.error("--scheduler needs --backend dask")
    try:
        sweep = Sweep(args.sweep, args.set)
        runs = sweep.plan()
        args.out = args.out or f"results/sweeps/{sweep.name}"
        out = Path(args.out)
        if args.force and (out / "runs").exists():
            shutil.rmtree(out / "runs")
        out.mkdir(parents=True, exist_ok=True)
        (out / "sweep.json").write_text(json.dumps(
            {"name": sweep.name, "base": str(sweep.base), "seed": sweep.seed,
             "samples": sweep.samples, "runs": [{k: r[k] for k in ("run", "group", "values",
                                                                  "overrides")} for r in runs]},
            indent=1) + "\n", encoding="utf-8")
        if args.report_only:
            records = {r["run"]: rec for r in runs if (rec := finished(out, r, args.run_flags))}
        else:
            check = subprocess.run([args.deformservo, "check", str(sweep.base)] +
                                   [a for o in runs[0]["overrides"] for a in ("--set", o)],
                                   capture_output=True, text=True)
            if check.returncode != 0:
                msg = (check.stderr or check.stdout).strip().splitlines()
                raise SweepError(sweep.file, 0, None, "the first run is not a valid experiment: "
                                 + (msg[0] if msg else f"deformservo check exit {check.returncode}"))
            records = execute(sweep, runs, args)
        groups = write_outputs(sweep, runs, records, args)
    except SweepError as e:
        print(f"deformservo sweep: {e}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print("\ndeformservo sweep: interrupted; finished runs are kept, run the same command "
              "to continue", file=sys.stderr)
        return 130
    except OSError as e:
        print(f"deformservo sweep: {e}", file=sys.stderr)
        return EXIT_FAILED
    for g in groups:
        rate = "-" if g["success_rate"] is None else f"{100 * g['success_rate']:.0f} %"
        print(f"{g['group']}: {g['converged']}/{g['runs'] - g['invalid']} converged ({rate}, "
              f"95 % CI {100 * g['ci95_low']:.0f}-{100 * g['ci95_high']:.0f} %)"
              if g["success_rate"] is not None else f"{g['group']}: no valid run")
    print(f"results in {out}/: report.md, runs.csv, runs.json, groups.csv, groups.md")
    return 0


if __name__ == "__main__":
    signal.signal(signal.SIGTERM, lambda *_: (_ for _ in ()).throw(KeyboardInterrupt()))
    sys.exit(main(sys.argv[1:]))
