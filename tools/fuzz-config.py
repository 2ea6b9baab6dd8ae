#!/usr/bin/env python3
"""Feeds mutated experiment and scene files to `deformservo check` and `deformservo run` and
reports every input the binary mishandles.

  tools/fuzz-config.py --bin-dir build/bin --count 1100 --jobs 2 --out /tmp/fuzz --json counts.json
  tools/fuzz-config.py --bin-dir build/bin --count 200 --seed 7 --run-seconds 30 --max-runs 50

Each case starts from one of the shipped config/*.yaml and the scene it names, copied into
OUT/cases/cNNNNN/ (the experiment's `scene` rewritten to the copy), and applies one to five
mutations to either file: a deleted key, a key duplicated with another value (text level), a
second YAML document, a value of another type, extreme numbers, lists of the wrong length,
unknown keys, very long strings and path components, non-UTF-8 bytes, an empty or truncated
file, YAML features (aliases, tags, deep nesting, CRLF, a BOM, tabs, NUL), bad override
entries in `scene_set` and `compare.members[].set`, a given y* target (often with a small_val
the start already meets) and physically meaningless values (a Young's modulus of 1 Pa or
1e300, a density of 1e9, gravity of 1e6, damping of 1e308, camera fx of 1e20 or 1e-300, a
100000 px wide image, a 200^3 mesh, 1000 substeps, ...).

Every case is checked (`deformservo check FILE`, 30 s) and classified:
  exit 2 naming the file (either file's path or base name) .......... refused clearly
  exit 2 naming a key but neither file ............................. refused, key only
  exit 0 ............................................................. passes check
  any other exit, a signal, a timeout, an exit 2 naming neither ..... DEFECT
Every case that passes (or a random sample of --max-runs of them) is then run with short
settings (`--set duration=0.5 --set outputs.video=false --set outputs.plots=false`, a fresh
--out, a wall timeout of --run-seconds) after `check FILE` with those same settings passed:
  exit 0 ............................................................. converged
  exit 1 with the run's own "FAILED: |dy| = ..." line ............... finished, not converged
  exit 1 naming the file or a key ................................... failed, named
  exit 2 (check passed) ............................................. DEFECT
  exit 1 naming neither, a signal, a timeout, any other exit ........ DEFECT
  converged with |dy(0)| = 0, a non-finite |dy(0)| or 0 servo ticks . DEFECT (summary.json)
Each DEFECT but a timeout is run again at the end (a binary rebuilt meanwhile can make one
vanish: marked "not reproduced"), and such a case with several mutations is retried with each
mutation alone to find the one that causes it. Defect cases are kept under OUT/cases/ (with
--keep-all every case is), a defect's run outputs in OUT/cases/cNNNNN/run-out/; --json also
lists every case with its mutations and the last line each stage printed.

Exit status: 0 when no DEFECT was found, 1 when one was, 2 for bad arguments.
"""

import argparse
import concurrent.futures
import copy
import errno
import json
import math
import os
import random
import re
import resource
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parent.parent
CHECK_SECONDS = 30
RUN_SETS = ["duration=0.5", "outputs.video=false", "outputs.plots=false"]
MEMORY_LIMIT = 8 << 30  # address space of every child: a runaway allocation fails, not the machine

# Classes. Those starting with DEFECT are defects; the others are the expected outcomes.
CHECK_REFUSED = "check: refused clearly (exit 2, names the file)"
CHECK_REFUSED_KEY = "check: refused (exit 2), names a key but not the file"
CHECK_PASSED = "check: passes (exit 0)"
D_CHECK_UNCLEAR = "DEFECT check: exit 2 naming neither the file nor a key"
D_CHECK_EXIT = "DEFECT check: unexpected exit status"
D_CHECK_SIGNAL = "DEFECT check: killed by a signal"
D_CHECK_TIMEOUT = "DEFECT check: timeout"
RUN_CONVERGED = "run: converged (exit 0)"
RUN_NOT_CONVERGED = "run: finished, not converged"
RUN_NOT_CONVERGED_NOTE = "run: finished, not converged, with a note (unstable plant, ...)"
RUN_FAILED_NAMED = "run: failed (exit 1), names the file or a key"
RUN_SETTINGS_REFUSED = "run: not run (check refuses the short settings)"
RUN_NOT_SAMPLED = "run: not run (not in the sample)"
D_RUN_REFUSED = "DEFECT run: check passed but the run refused it (exit 2)"
D_RUN_UNCLEAR = "DEFECT run: exit 1 naming neither the file nor a key"
D_RUN_EXIT = "DEFECT run: unexpected exit status"
D_RUN_SIGNAL = "DEFECT run: killed by a signal"
D_RUN_TIMEOUT = "DEFECT run: timeout"
D_RUN_MEANINGLESS = "DEFECT run: meaningless material reported as converged"
CHECK_CLASSES = [CHECK_REFUSED, CHECK_REFUSED_KEY, CHECK_PASSED, D_CHECK_UNCLEAR, D_CHECK_EXIT,
                 D_CHECK_SIGNAL, D_CHECK_TIMEOUT]
RUN_CLASSES = [RUN_CONVERGED, RUN_NOT_CONVERGED, RUN_NOT_CONVERGED_NOTE, RUN_FAILED_NAMED,
               RUN_SETTINGS_REFUSED, RUN_NOT_SAMPLED, D_RUN_REFUSED, D_RUN_UNCLEAR, D_RUN_EXIT,
               D_RUN_SIGNAL, D_RUN_TIMEOUT, D_RUN_MEANINGLESS]

# Keys of the experiment and scene formats (docs/experiments.md, docs/scenes.md), besides those
# of the shipped files: a message naming one of them as `key:` or `a.b.key:` names a key.
DOC_KEYS = """name description scene scene_set plant period duration small_val hold seed camera
width height fx fy cx cy eye target up distortion noise frame_rate tracker type dropout
delay_frames image_noise features marker markers reference sign y_star displacement
scene_target ramp settle estimator gamma controller law Ky D alpha lambda flow_gamma
sdot_observer accel exploration speed pinv singular_threshold max_damping ks K2 Gamma2 samples
approach_gain path amplitude robot arm velocity_limits saturation joint_velocity_limit
base_offset outputs trace log plots video video_fps oracle_period compare by members set
simulation tick substeps gravity cg_tolerance cg_max_iterations newton_iterations
collision_margin object centre size nodes material model young_modulus poisson_ratio density
damping mass_damping fixtures min max effector anchor rod_radius rod_axis rod_length position
radius""".split()

EXTREMES = ["1e300", "-1e300", "1e-300", "0", "-1", ".nan", "nan", ".inf", "-.inf", "inf",
            "99999999999999999999999", "-99999999999999999999999", "9223372036854775808",
            "4294967296", "2147483648", "-2147483649", "1e309", "4.9e-324", "-0", "0x7fffffff"]
TYPE_CHANGES = [("a string", "fuzz"), ("a quoted number", "'3'"), ("a list", "[1, 2]"),
                ("a map", "{a: 1}"), ("a bool", "true"), ("null", "null"), ("null", "~"),
                ("an empty string", "''"), ("a nested list", "[[1], [2]]"), ("a number", "3.5"),
                ("an empty map", "{}"), ("an empty list", "[]")]
UNKNOWN_KEYS = ["fuzz_unknown", "youngs_modulus", "Duration", "camera_fx", "x" * 300, "''",
                "'1'", "'null'", "'name '"]
TAGS = ["!!str 5", "!!binary aGVsbG8=", "!fuzz 1", "!!float 1", "!!int '3'", "!!map {}",
        "!!seq []", "!!null ''", "!<tag:yaml.org,2002:str> 0.5"]
OVERRIDES = ["fuzz.key=1", "duration=", "=5", "features.99.marker=0", "features.-1.marker=0",
             "features.0.marker=99999999999999999999", "x" * 300 + "=1", "scene=nowhere.yaml",
             "compare.members=[]", "name=" + "n" * 300, "material.young_modulus=1",
             "material.young_modulus=1e300", "material.density=1e9",
             "simulation.gravity=[0, 0, 1e6]", "object.nodes=[200, 200, 200]",
             "simulation.substeps=1000", "camera.fx=1e-300", "markers.7.position=[0, 0, 0]",
             "object.nodes=[3, 3", "material.young_modulus=.nan", "period=1e-300",
             "controller.Ky=1e300", "estimator.type=" + "e" * 300, "", "no_equals_sign",
             "a..b=1", "material=1", "controller.law=adaptive"]


def physical(base_scene):
    """(target file, dotted key, raw YAML value) of physically meaningless settings."""
    cam = [("scene", "camera.fx", "1e20"), ("scene", "camera.fx", "1e-300"),
           ("scene", "camera.fy", "1e20"), ("scene", "camera.width", "100000"),
           ("exp", "camera.fx", "1e20"), ("exp", "camera.fx", "1e-300"),
           ("exp", "camera.width", "100000"), ("exp", "camera.height", "100000"),
           ("scene", "camera.width", "8192"), ("scene", "camera.height", "8192"),
           ("scene", "camera.frame_rate", "1e-300"), ("exp", "camera.frame_rate", "1e4"),
           ("scene", "camera.noise", "1e300"), ("scene", "camera.distortion", "[1e300, 0, 0, 0, 0]"),
           ("scene", "camera.eye", str(base_scene["camera"]["target"])),
           ("scene", "camera.up", "[0, 0, 0]"), ("scene", "camera.cx", "1e300")]
    mat = [("scene", "material.young_modulus", v) for v in ("1", "0.5", "1e-300", "1e300", "0")]
    mat += [("scene", "material.density", "1e9"), ("scene", "material.density", "1e-300"),
            ("scene", "material.damping", "1e308"), ("scene", "material.mass_damping", "1e308"),
            ("scene", "material.poisson_ratio", "0.49"),
            ("scene", "simulation.gravity", "[0, 0, 1e6]"),
            ("scene", "simulation.gravity", "[1e6, 0, -9.81]"),
            ("scene", "simulation.gravity", "[0, 0, -1e300]"),
            ("scene", "object.nodes", "[200, 200, 200]"), ("scene", "object.nodes", "[36, 36, 36]"),
            ("scene", "simulation.substeps", "1000"), ("scene", "simulation.substeps", "100"),
            ("scene", "simulation.tick", "1e-300"), ("scene", "simulation.tick", "10"),
            ("scene", "simulation.cg_max_iterations", "0"),
            ("scene", "simulation.newton_iterations", "100000"),
            ("scene", "simulation.cg_tolerance", "1e300"),
            ("scene", "simulation.collision_margin", "1e300"),
            ("scene", "object.size", "[1e-9, 1e-9, 1e-9]"),
            ("scene", "object.centre", "[1e300, 0, 0]"),
            ("scene", "markers.0.position", "[1000, 0, 0]"),
            ("scene", "effector.anchor", "[1e300, 0, 0]")]
    exp = [("exp", "period", "1e-300"), ("exp", "period", "1e6"), ("exp", "period", "0.0001"),
           ("exp", "small_val", "1e300"), ("exp", "small_val", "0"), ("exp", "hold", "1e300"),
           ("exp", "hold", "0"), ("exp", "robot.velocity_limits", "[1e300, 1e300, 1e300]"),
           ("exp", "robot.velocity_limits", "[0, 0, 0]"), ("exp", "controller.Ky", "1e300"),
           ("exp", "controller.D", "0"), ("exp", "tracker.noise", "1e300"),
           ("exp", "tracker.dropout", "1"), ("exp", "tracker.delay_frames", "1000000"),
           ("exp", "target.displacement", "[1000, 0, 0]"),
           ("exp", "target.displacement", "[0, 0, 0]"), ("exp", "target.ramp", "1e300"),
           ("exp", "target.settle", "1e300"), ("exp", "outputs.video_fps", "1e-300"),
           ("exp", "outputs.oracle_period", "1e-300"), ("exp", "seed", "-1"),
           ("exp", "controller.exploration.period", "1e300"),
           ("exp", "controller.exploration.speed", "[1e300, 1e300, 1e300]"),
           ("exp", "controller.flow_gamma", "1e300"), ("exp", "controller.lambda", "1e300"),
           ("exp", "estimator.gamma", "[1e300, 1e300]"), ("exp", "tracker.image_noise", "1e300"),
           ("exp", "controller.path.period", "[0, 0, 0]")]
    return cam + mat + exp


# --------------------------------------------------------------------------------- trees


def dotted(path):
    return ".".join(str(p) for p in path) if path else "(the top level)"


def all_paths(node, prefix=()):
    """Every node below the root, parents before children."""
    if isinstance(node, dict):
        items = list(node.items())
    elif isinstance(node, list):
        items = list(enumerate(node))
    else:
        return
    for k, v in items:
        yield prefix + (k,), v
        yield from all_paths(v, prefix + (k,))


def get(node, path):
    for p in path:
        node = node[p]
    return node


def put(tree, path, value):
    """Sets tree[path] = value, creating maps on the way (a scalar on the way becomes a map)."""
    node = tree
    for i, p in enumerate(path[:-1]):
        nxt = node[p] if (isinstance(node, dict) and p in node) or \
            (isinstance(node, list) and isinstance(p, int) and p < len(node)) else None
        if not isinstance(nxt, (dict, list)):
            nxt = {}
            if isinstance(node, list) and (not isinstance(p, int) or p >= len(node)):
                node.append(nxt)
                path = path[:i] + (len(node) - 1,) + path[i + 1:]
            else:
                node[p] = nxt
        node = nxt
    last = path[-1]
    if isinstance(node, list):
        if isinstance(last, int) and last < len(node):
            node[last] = value
        else:
            node.append(value)
    else:
        node[last] = value


def split_key(key):
    return tuple(int(p) if p.isdigit() else p for p in key.split("."))


class Ctx:
    """One case being built: both trees, whether each was changed at tree level, the raw YAML
    texts that stand in for placeholders, and the text-level operations still to apply."""

    def __init__(self, base):
        self.base = base
        self.tree = {"exp": copy.deepcopy(base["exp_tree"]), "scene": copy.deepcopy(base["scene_tree"])}
        self.dirty = {"exp": False, "scene": False}
        self.raw = {}
        self.post = {"exp": [], "scene": []}  # (phase, function); 1: str, 2: bytes, 3: final

    def raw_value(self, text):
        token = f"ZZFUZZRAW{len(self.raw):04d}ZZ"
        self.raw[token] = text
        return token


# ---------------------------------------------------------------------------- mutations
# Each takes (ctx, rng, target) and returns what it did, or None when it does not apply.


def m_delete(ctx, rng, t):
    paths = [p for p, _ in all_paths(ctx.tree[t])]
    if not paths:
        return None
    path = rng.choice(paths)
    parent = get(ctx.tree[t], path[:-1])
    del parent[path[-1]]
    ctx.dirty[t] = True
    return f"{t}: delete {dotted(path)}"


def m_type(ctx, rng, t):
    paths = [p for p, _ in all_paths(ctx.tree[t])]
    path = rng.choice(paths)
    what, text = rng.choice(TYPE_CHANGES)
    put(ctx.tree[t], path, ctx.raw_value(text))
    ctx.dirty[t] = True
    return f"{t}: {dotted(path)} becomes {what}: {text}"


def m_extreme(ctx, rng, t):
    paths = [p for p, v in all_paths(ctx.tree[t])
             if isinstance(v, (int, float)) and not isinstance(v, bool)]
    if not paths:
        return None
    path = rng.choice(paths)
    text = rng.choice(EXTREMES)
    put(ctx.tree[t], path, ctx.raw_value(text))
    ctx.dirty[t] = True
    return f"{t}: {dotted(path)} = {text}"


def m_list_length(ctx, rng, t):
    paths = [(p, v) for p, v in all_paths(ctx.tree[t]) if isinstance(v, list) and v]
    if not paths:
        return None
    path, v = rng.choice(paths)
    how = rng.choice(["drop the last", "empty", "repeat the last", "add three", "keep one"])
    if how == "drop the last":
        v.pop()
    elif how == "empty":
        v.clear()
    elif how == "repeat the last":
        v.append(copy.deepcopy(v[-1]))
    elif how == "add three":
        v.extend(copy.deepcopy(v[-1]) for _ in range(3))
    else:
        del v[1:]
    ctx.dirty[t] = True
    return f"{t}: {dotted(path)}: {how} element(s) (now {len(v)})"


def m_unknown(ctx, rng, t):
    maps = [()] + [p for p, v in all_paths(ctx.tree[t]) if isinstance(v, dict)]
    path = rng.choice(maps)
    key = rng.choice(UNKNOWN_KEYS)
    token = ctx.raw_value(key)
    get(ctx.tree[t], path)[token] = 1
    ctx.dirty[t] = True
    shown = key if len(key) < 40 else f"{key[:5]}... ({len(key)} chars)"
    return f"{t}: unknown key {shown} in {dotted(path)}"


def m_long(ctx, rng, t):
    exp = ctx.tree["exp"]
    choices = ["scene_file", "scene_dir", "scene_abs", "name", "description", "string"]
    if isinstance(exp.get("compare"), dict) and exp["compare"].get("members"):
        choices.append("member")
    how = rng.choice(choices)
    if how == "scene_file":
        exp["scene"] = "s" * 300 + ".yaml"
        what = "exp: scene = a 305-character file name"
    elif how == "scene_dir":
        exp["scene"] = "d" * 256 + "/" + ctx.base["scene_name"]
        what = "exp: scene = a 256-character directory component"
    elif how == "scene_abs":
        exp["scene"] = "/" + "/".join(["a" * 200] * 25) + ".yaml"
        what = "exp: scene = a 5000-character absolute path"
    elif how == "name":
        exp["name"] = "n" * 300
        what = "exp: name = 300 characters"
    elif how == "description":
        ctx.tree[t]["description"] = "d" * 100000
        ctx.dirty[t] = True
        return f"{t}: description = 100000 characters"
    elif how == "member":
        members = exp["compare"]["members"]
        i = rng.randrange(len(members))
        if isinstance(members[i], dict):
            members[i]["name"] = "m" * 300
        what = f"exp: compare.members.{i}.name = 300 characters"
    else:
        paths = [p for p, v in all_paths(ctx.tree[t]) if isinstance(v, str)]
        path = rng.choice(paths)
        text = rng.choice(["x" * 300, "\u00e9" * 300, "x" * 100000, "a/" * 200])
        put(ctx.tree[t], path, text)
        ctx.dirty[t] = True
        return f"{t}: {dotted(path)} = a {len(text)}-character string"
    ctx.dirty["exp"] = True
    return what


def m_physical(ctx, rng, t):
    target, key, text = rng.choice(physical(ctx.base["scene_tree"]))
    put(ctx.tree[target], split_key(key), ctx.raw_value(text))
    ctx.dirty[target] = True
    return f"{target}: {key} = {text}"


def m_override(ctx, rng, t):
    exp = ctx.tree["exp"]
    lists = []
    if isinstance(exp.get("scene_set"), list):
        lists.append(("scene_set",))
    comp = exp.get("compare")
    if isinstance(comp, dict) and isinstance(comp.get("members"), list):
        for i, m in enumerate(comp["members"]):
            if isinstance(m, dict) and isinstance(m.get("set"), list):
                lists.append(("compare", "members", i, "set"))
    if not lists or rng.random() < 0.4:
        path = ("scene_set",)
        if not isinstance(exp.get("scene_set"), list):
            exp["scene_set"] = []
    else:
        path = rng.choice(lists)
    entry = rng.choice(OVERRIDES)
    get(exp, path).append(entry)
    ctx.dirty["exp"] = True
    shown = entry if len(entry) < 60 else f"{entry[:12]}... ({len(entry)} chars)"
    return f"exp: {dotted(path)} += {shown!r}"


def m_alias(ctx, rng, t):
    nodes = [(p, v) for p, v in all_paths(ctx.tree[t]) if isinstance(v, (dict, list))]
    paths = [p for p, _ in all_paths(ctx.tree[t])]
    if not nodes:
        return None
    src, value = rng.choice(nodes)
    dst = [p for p in paths if p[:len(src)] != src and src[:len(p)] != p]
    if not dst:
        return None
    d = rng.choice(dst)
    put(ctx.tree[t], d, value)  # the same object twice: the dump writes an anchor and an alias
    ctx.dirty[t] = True
    return f"{t}: {dotted(d)} = *alias of {dotted(src)}"


def m_tag(ctx, rng, t):
    paths = [p for p, v in all_paths(ctx.tree[t]) if not isinstance(v, (dict, list))]
    path = rng.choice(paths)
    text = rng.choice(TAGS)
    put(ctx.tree[t], path, ctx.raw_value(text))
    ctx.dirty[t] = True
    return f"{t}: {dotted(path)} = {text}"


def m_deep(ctx, rng, t):
    paths = [p for p, v in all_paths(ctx.tree[t]) if not isinstance(v, (dict, list))]
    path = rng.choice(paths)
    n = rng.choice([200, 2000, 100000])
    kind = rng.choice(["[", "{a: "])
    text = kind * n + "1" + ("]" if kind == "[" else "}") * n
    put(ctx.tree[t], path, ctx.raw_value(text))
    ctx.dirty[t] = True
    return f"{t}: {dotted(path)} = {n} nested {'lists' if kind == '[' else 'maps'}"


def m_y_star(ctx, rng, t):
    """The target as a given y* (no guard reads it on the plant), often with a small_val that
    the start already meets: a run that 'converges' at its first tick."""
    exp = ctx.tree["exp"]
    feats = exp.get("features") if isinstance(exp.get("features"), list) else []
    h = sum(2 if isinstance(f, dict) and f.get("type") == "point" else 1 for f in feats) or 1
    values = [rng.choice([0.0, 0.3, -0.3, 100.0]) for _ in range(h)]
    exp["target"] = {"y_star": values}
    what = f"exp: target = {{y_star: {values}}}"
    if rng.random() < 0.6:
        sv = rng.choice(["1e6", "1000", "10"])
        exp["small_val"] = ctx.raw_value(sv)
        what += f", small_val = {sv}"
    ctx.dirty["exp"] = True
    return what


KEY_LINE = re.compile(r"^( *)(- )?([A-Za-z_][A-Za-z0-9_]*):(?: (.*))?$")


def dup_key(text, rng, log):
    lines = text.split("\n")
    cands = [i for i, ln in enumerate(lines) if KEY_LINE.match(ln)]
    flows = [m for m in re.finditer(r"\{([A-Za-z_]\w*): ", text)]
    if flows and (not cands or rng.random() < 0.2):
        m = rng.choice(flows)
        val = rng.choice(["1", "dup", "[1]"])
        log.append(f"duplicate key {m.group(1)} inside a flow map ({m.group(1)}: {val} first)")
        return text[:m.start()] + "{" + f"{m.group(1)}: {val}, " + text[m.start() + 1:]
    if not cands:
        return text
    i = rng.choice(cands)
    m = KEY_LINE.match(lines[i])
    col = len(m.group(1)) + (2 if m.group(2) else 0)
    key, value = m.group(3), (m.group(4) or "").split(" #")[0].strip()
    j = i + 1
    while j < len(lines):
        s = lines[j]
        if s.strip() and not s.lstrip().startswith("#") and len(s) - len(s.lstrip(" ")) <= col:
            break
        j += 1
    other = [v for v in ["0", "1", "-1", "dup", "[1, 2]", "{a: 1}", "true", "2.5"] if v != value]
    new = rng.choice(other)
    lines.insert(j, " " * col + f"{key}: {new}")
    log.append(f"duplicate key {key} (line {i + 1}; the copy {key}: {new} on line {j + 1})")
    return "\n".join(lines)


def second_doc(text, rng, log):
    how = rng.randrange(5)
    if how == 0:
        log.append("a second document: a copy of the file")
        return text.rstrip("\n") + "\n---\n" + text
    if how == 1:
        log.append("a second document: name: second")
        return text.rstrip("\n") + "\n---\nname: second\n"
    if how == 2:
        log.append("a second, empty document (a trailing ---)")
        return text.rstrip("\n") + "\n---\n"
    if how == 3:
        log.append("a document end and a second document: ... --- {}")
        return text.rstrip("\n") + "\n...\n---\n{}\n"
    log.append("a first document before the file: --- fuzz: 1 ---")
    return "---\nfuzz: 1\n---\n" + text


def encoding(text, rng, log):
    how = rng.randrange(4)
    if how == 0:
        log.append("CRLF line ends")
        return text.replace("\n", "\r\n")
    if how == 1:
        log.append("a UTF-8 byte-order mark")
        return "\ufeff" + text
    if how == 2:
        lines = text.split("\n")
        cands = [i for i, ln in enumerate(lines) if ln.startswith("  ")]
        if not cands:
            return text
        i = rng.choice(cands)
        lines[i] = "\t" + lines[i][2:]
        log.append(f"a tab in the indentation of line {i + 1}")
        return "\n".join(lines)
    pos = rng.randrange(len(text) + 1)
    log.append(f"a NUL character at offset {pos}")
    return text[:pos] + "\0" + text[pos:]


def non_utf8(data, rng, log):
    bad = rng.choice([b"\xff", b"\xfe\xff", b"\xc3\x28", b"\xed\xa0\x80", b"\xc0\xaf", b"\x80abc"])
    lines = data.split(b"\n")
    cands = [i for i, ln in enumerate(lines) if b":" in ln and not ln.lstrip().startswith(b"#")]
    if not cands:
        return data + bad
    i = rng.choice(cands)
    ln = lines[i]
    where = rng.choice(["value", "key", "comment"])
    if where == "value":
        lines[i] = ln.rstrip() + bad if not ln.rstrip().endswith(b":") else ln + b" " + bad
    elif where == "key":
        k = ln.index(b":")
        lines[i] = ln[:k] + bad + ln[k:]
    else:
        lines[i] = ln + b"  # " + bad
    log.append(f"non-UTF-8 bytes {bad!r} in the {where} of line {i + 1}")
    return b"\n".join(lines)


def truncate(data, rng, log):
    if not data:
        return data
    pos = rng.randrange(len(data))
    log.append(f"truncated to {pos} of {len(data)} bytes")
    return data[:pos]


def empty(data, rng, log):
    text = rng.choice([b"", b"\n", b"# only a comment\n", b"---\n", b"~\n", b"[]\n",
                       b"just a string\n", b"\0", b"{}\n", b"- 1\n- 2\n"])
    log.append(f"the whole file is {text!r}")
    return text


def text_op(phase, fn):
    def op(ctx, rng, t):
        log = []
        ctx.post[t].append((phase, fn, rng, log))
        return (t, log)  # the log is filled in when the text is written
    return op


MUTATIONS = {  # name: (function, weight)
    "delete": (m_delete, 10), "type": (m_type, 10), "extreme": (m_extreme, 12),
    "list_length": (m_list_length, 8), "unknown_key": (m_unknown, 8), "long": (m_long, 6),
    "physical": (m_physical, 30), "override": (m_override, 4), "alias": (m_alias, 2),
    "tag": (m_tag, 2), "deep": (m_deep, 1), "y_star": (m_y_star, 4),
    "duplicate_key": (text_op(1, dup_key), 10), "second_doc": (text_op(1, second_doc), 6),
    "encoding": (text_op(1, encoding), 3), "non_utf8": (text_op(2, non_utf8), 6),
    "truncate": (text_op(3, truncate), 6), "empty": (text_op(3, empty), 3),
}
COUNT_WEIGHTS = [(1, 50), (2, 25), (3, 15), (4, 7), (5, 3)]


def weighted(rng, pairs):
    total = sum(w for _, w in pairs)
    x = rng.uniform(0, total)
    for v, w in pairs:
        x -= w
        if x <= 0:
            return v
    return pairs[-1][0]


# ---------------------------------------------------------------------------- the cases


def load_bases():
    bases = []
    for exp_path in sorted((ROOT / "config").glob("*.yaml")):
        exp_text = exp_path.read_text(encoding="utf-8")
        exp_tree = yaml.safe_load(exp_text)
        scene_path = (exp_path.parent / exp_tree["scene"]).resolve()
        scene_text = scene_path.read_text(encoding="utf-8")
        bases.append({"name": exp_path.stem, "exp_text": exp_text, "exp_tree": exp_tree,
                      "scene_text": scene_text, "scene_tree": yaml.safe_load(scene_text),
                      "scene_name": scene_path.name})
    return bases


def known_keys(bases):
    keys = set(DOC_KEYS)
    for b in bases:
        for tree in (b["exp_tree"], b["scene_tree"]):
            keys.update(p[-1] for p, _ in all_paths(tree) if isinstance(p[-1], str))
    keys.add("fuzz_unknown")
    return keys


def dump(tree, raw):
    text = yaml.safe_dump(tree, sort_keys=False, default_flow_style=None, width=10 ** 7,
                          allow_unicode=True)
    for token, value in raw.items():
        text = text.replace(token, value)
    return text


def build_case(cid, base, ops, case_dir):
    """Writes the case's two files; returns its description. ops: [(kind, target, seed)]."""
    ctx = Ctx(base)
    exp_file = case_dir / f"{cid}.yaml"
    scene_file = case_dir / f"{cid}-scene.yaml"
    ctx.tree["exp"]["scene"] = scene_file.name
    done = []
    for kind, target, seed in ops:
        rng = random.Random(seed)
        r = MUTATIONS[kind][0](ctx, rng, target)
        if r is not None:
            done.append((kind, r))
    texts = {}
    for t in ("exp", "scene"):
        if ctx.dirty[t]:
            text = dump(ctx.tree[t], ctx.raw)
        elif t == "exp":
            text = re.sub(r"(?m)^scene: .*$", f"scene: {scene_file.name}", base["exp_text"], 1)
        else:
            text = base["scene_text"]
        for phase in (1, 2, 3):
            for ph, fn, rng, log in ctx.post[t]:
                if ph != phase:
                    continue
                if phase == 1:
                    text = fn(text, rng, log)
                else:
                    if isinstance(text, str):
                        text = text.encode("utf-8")
                    text = fn(text, rng, log)
        texts[t] = text if isinstance(text, bytes) else text.encode("utf-8")
    case_dir.mkdir(parents=True, exist_ok=True)
    exp_file.write_bytes(texts["exp"])
    scene_file.write_bytes(texts["scene"])
    described = []
    for kind, r in done:
        if isinstance(r, tuple):
            t, log = r
            described.append(f"{t}: " + ("; ".join(log) if log else f"{kind} (no change)"))
        else:
            described.append(r)
    scene_ref = ctx.tree["exp"].get("scene") if isinstance(ctx.tree["exp"], dict) else None
    return {"id": cid, "base": base["name"], "ops": ops, "mutations": described,
            "dir": str(case_dir), "exp": str(exp_file), "scene": str(scene_file),
            "scene_ref": scene_ref if isinstance(scene_ref, str) else None}


def plan_cases(bases, count, rng):
    plans = []
    for i in range(count):
        base = rng.choice(bases)
        k = weighted(rng, COUNT_WEIGHTS)
        ops = []
        for _ in range(k):
            kind = weighted(rng, [(n, w) for n, (_, w) in MUTATIONS.items()])
            target = "exp" if rng.random() < 0.6 else "scene"
            ops.append((kind, target, rng.randrange(1 << 62)))
        plans.append((f"c{i:05d}", base, ops))
    return plans


# ------------------------------------------------------------------------------ running


class Runner:
    def __init__(self, bin_dir):
        self.binary = Path(bin_dir).resolve() / "deformservo"
        self.lock = threading.Lock()
        self.retries = 0

    def wait_binary(self):
        for _ in range(120):  # the binary may be replaced by a rebuild for a few seconds
            if self.binary.is_file() and os.access(self.binary, os.X_OK):
                return
            time.sleep(1)
        raise SystemExit(f"fuzz-config: {self.binary} is missing")

    def __call__(self, args, timeout, cwd):
        argv = [str(self.binary)] + args
        for _attempt in range(30):
            self.wait_binary()
            start = time.monotonic()
            try:
                p = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                     stdin=subprocess.DEVNULL, cwd=cwd, start_new_session=True)
            except OSError as e:
                if e.errno in (errno.ENOENT, errno.ETXTBSY, errno.EACCES, errno.ENOEXEC):
                    with self.lock:
                        self.retries += 1
                    time.sleep(2)
                    continue
                raise
            timed_out = False
            try:
                out, err = p.communicate(timeout=timeout)
            except subprocess.TimeoutExpired:
                timed_out = True
                try:
                    os.killpg(p.pid, signal.SIGKILL)
                except ProcessLookupError:
                    pass
                out, err = p.communicate()
            elapsed = time.monotonic() - start
            rc = p.returncode
            if not timed_out and rc in (126, 127):
                with self.lock:
                    self.retries += 1
                time.sleep(2)
                continue
            return {"argv": argv, "rc": None if timed_out else rc, "timeout": timed_out,
                    "seconds": round(elapsed, 2),
                    "stdout": out.decode("utf-8", "replace"),
                    "stderr": err.decode("utf-8", "replace")}
        raise SystemExit(f"fuzz-config: cannot start {self.binary}")


def names_file(text, case):
    names = [case["exp"], Path(case["exp"]).name, case["scene"], Path(case["scene"]).name]
    if case.get("scene_ref"):
        ref = case["scene_ref"]
        names += [ref[:60], Path(ref).name[:60]] if ref else []
    return any(n and n in text for n in names)


KEY_MENTION = re.compile(r"([A-Za-z_][\w]*(?:\.[\w\-]+)*)\s*:")


def names_key(text, keys):
    for m in KEY_MENTION.finditer(text):
        if any(part in keys for part in m.group(1).split(".")):
            return True
    return False


def output(r):
    return (r["stdout"] + r["stderr"]).strip()


def classify_check(r, case, keys):
    if r["timeout"]:
        return D_CHECK_TIMEOUT
    rc = r["rc"]
    if rc < 0:
        return D_CHECK_SIGNAL
    if rc == 0:
        return CHECK_PASSED
    if rc == 2:
        text = output(r)
        if names_file(text, case):
            return CHECK_REFUSED
        return CHECK_REFUSED_KEY if names_key(text, keys) else D_CHECK_UNCLEAR
    return D_CHECK_EXIT


FAILED_LINE = re.compile(r"^deformservo: .*: FAILED: \|dy\| = ", re.M)


def summaries(out_dir):
    found = []
    for p in sorted(Path(out_dir).rglob("summary.json")):
        try:
            found.append((p, json.loads(p.read_text(encoding="utf-8"))))
        except (OSError, ValueError) as e:
            found.append((p, {"unreadable": str(e)}))
    return found


def meaningless(out_dir):
    """What makes a converged run meaningless, or None."""
    for p, s in summaries(out_dir):
        if not s.get("converged"):
            continue
        e0, ticks = s.get("initial_error_norm"), s.get("ticks")
        rel = p.parent.name
        if e0 is None or not isinstance(e0, (int, float)) or not math.isfinite(e0):
            return f"{rel}/summary.json: converged with initial_error_norm = {e0}"
        if e0 == 0:
            return f"{rel}/summary.json: converged with initial_error_norm = 0"
        if ticks == 0:
            return f"{rel}/summary.json: converged after 0 servo ticks (|dy(0)| = {e0:.4g})"
    return None


def classify_run(r, case, keys, out_dir):
    if r["timeout"]:
        return D_RUN_TIMEOUT, None
    rc, text = r["rc"], output(r)
    if rc < 0:
        return D_RUN_SIGNAL, None
    if rc == 0:
        why = meaningless(out_dir)
        return (D_RUN_MEANINGLESS, why) if why else (RUN_CONVERGED, None)
    if rc == 2:
        return D_RUN_REFUSED, None
    if rc == 1 and FAILED_LINE.search(text) and "run failed:" not in text:
        why = meaningless(out_dir)
        if why:
            return D_RUN_MEANINGLESS, why
        others = [ln for ln in r["stderr"].splitlines() if ln.strip() and not FAILED_LINE.match(ln)]
        return (RUN_NOT_CONVERGED_NOTE if others else RUN_NOT_CONVERGED), None
    if rc == 1:
        if names_file(text, case) or names_key(text, keys):
            return RUN_FAILED_NAMED, None
        return D_RUN_UNCLEAR, None
    return D_RUN_EXIT, None


def signature(cls, r, case):
    """What groups defects of one cause: the class and the last message, numbers elided."""
    if r is None:
        return cls
    if r["timeout"]:
        return cls
    if r["rc"] is not None and r["rc"] < 0:
        return f"{cls}: {signal.Signals(-r['rc']).name if -r['rc'] in signal.valid_signals() else r['rc']}"
    lines = [ln for ln in (r["stderr"] or r["stdout"]).splitlines() if ln.strip()]
    own = [ln for ln in lines if ln.startswith("deformservo:")]  # not "Run with --help ..."
    msg = (own or lines)[-1] if lines else f"(no output, exit {r['rc']})"
    for n in (case["exp"], case["scene"], Path(case["exp"]).name, Path(case["scene"]).name):
        msg = msg.replace(n, "FILE")
    msg = re.sub(r"(.)\1{20,}", r"\1...", msg)
    msg = re.sub(r"(?<![\w.])/[^\s\]\[:'\"]+", "PATH", msg)
    msg = re.sub(r"[-+]?\d+(\.\d+)?([eE][-+]?\d+)?", "N", msg)
    msg = re.sub(r"N(\s+N)+", "N N", msg)  # vectors printed with padding
    msg = re.sub(r"'[^']*'", "'...'", msg)
    return f"{cls}: {msg[:200]}"


def is_defect(cls):
    return cls.startswith("DEFECT")


def run_case(case, runner, keys, run_root, seconds, keep_run=False):
    """The run stage of a case that passed check: (class, detail, result, check-with-sets)."""
    sets = []
    for s in RUN_SETS:
        sets += ["--set", s]
    pre = runner(["check", case["exp"]] + sets, CHECK_SECONDS, case["dir"])
    if pre["rc"] != 0:
        return RUN_SETTINGS_REFUSED, None, pre, pre
    out_dir = Path(tempfile.mkdtemp(prefix=case["id"] + "-", dir=run_root))
    r = runner(["run", case["exp"], "--out", str(out_dir), "--quiet"] + sets, seconds, case["dir"])
    cls, detail = classify_run(r, case, keys, out_dir)
    r["out_dir"] = str(out_dir)
    if is_defect(cls) or keep_run:
        dest = Path(case["dir"]) / "run-out"
        shutil.rmtree(dest, ignore_errors=True)
        shutil.move(str(out_dir), dest)
        r["kept_out"] = str(dest)
    else:
        shutil.rmtree(out_dir, ignore_errors=True)
    return cls, detail, r, pre


def evaluate(case, runner, keys, run_root, seconds, do_run):
    r = runner(["check", case["exp"]], CHECK_SECONDS, case["dir"])
    case["check"] = r
    case["check_class"] = classify_check(r, case, keys)
    case["run_class"] = None
    if case["check_class"] == CHECK_PASSED and do_run:
        cls, detail, rr, pre = run_case(case, runner, keys, run_root, seconds)
        case["run_class"], case["run_detail"], case["run"], case["check_sets"] = cls, detail, rr, pre
    return case


def defect_class(case):
    for c in (case.get("check_class"), case.get("run_class")):
        if c and is_defect(c):
            return c
    return None


def defect_result(case):
    if case.get("check_class") and is_defect(case["check_class"]):
        return case["check"]
    return case.get("run")


def command_line(r):
    """The command as a shell line; a run's temporary --out becomes a fresh directory."""
    def q(a):
        if a == r.get("out_dir"):
            return "$(mktemp -d)"
        return a if re.fullmatch(r"[\w./=,:+\-]+", a) else "'" + a.replace("'", "'\\''") + "'"
    return " ".join(q(a) for a in r["argv"])


def clip(text, n=1500, line=400):
    """At most n characters, and at most `line` of each line (long paths fill whole screens)."""
    lines = [ln if len(ln) <= line else ln[:line] + f"... ({len(ln) - line} more characters)"
             for ln in text.splitlines()]
    text = "\n".join(lines)
    return text if len(text) <= n else text[:n] + f"\n... ({len(text) - n} more characters)"


def show_file(path, n=1200):
    try:
        data = Path(path).read_bytes()
    except OSError as e:
        return f"(cannot read: {e})"
    text = data.decode("utf-8", "backslashreplace")
    return clip(text, n)


def case_line(c):
    """One case in a line of the JSON: what was done to it and how each stage ended."""
    def last(r):
        if not r:
            return None
        lines = [ln for ln in (r["stderr"] or r["stdout"]).splitlines() if ln.strip()]
        return clip(lines[-1], 300, 300) if lines else None
    return {"id": c["id"], "base": c["base"], "mutations": c["mutations"],
            "check": c["check_class"], "check_exit": c["check"]["rc"],
            "check_message": last(c["check"]) if c["check"]["rc"] != 0 else None,
            "run": c.get("run_class"), "run_exit": (c.get("run") or {}).get("rc"),
            "run_message": last(c.get("run")), "run_seconds": (c.get("run") or {}).get("seconds")}


# --------------------------------------------------------------------------------- main


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter,
                                 epilog="\n\n".join(__doc__.split("\n\n")[1:]))
    ap.add_argument("--bin-dir", required=True, help="the directory of the deformservo binary")
    ap.add_argument("--count", type=int, required=True, help="how many mutated cases")
    ap.add_argument("--seed", type=int, default=1, help="random seed (default 1)")
    ap.add_argument("--run-seconds", type=float, default=60,
                    help="wall timeout of each run (default 60)")
    ap.add_argument("--jobs", type=int, default=2, help="cases at a time (default 2)")
    ap.add_argument("--max-runs", type=int, default=0,
                    help="run at most this many of the cases that pass check, a random sample "
                         "(default 0: all)")
    ap.add_argument("--check-only", action="store_true", help="check the cases, run none")
    ap.add_argument("--out", help="where the cases are written (default: a new temporary "
                                  "directory); defect cases are kept there")
    ap.add_argument("--json", help="also writes the counts and the defects to this file")
    ap.add_argument("--keep-all", action="store_true", help="keep every case, not only defects")
    ap.add_argument("--no-reduce", action="store_true",
                    help="do not retry a multi-mutation defect with each mutation alone")
    a = ap.parse_args()
    if a.count < 1 or a.jobs < 1 or a.run_seconds <= 0 or a.max_runs < 0:
        ap.error("--count and --jobs must be >= 1, --run-seconds > 0, --max-runs >= 0")
    runner = Runner(a.bin_dir)
    if not runner.binary.is_file():
        ap.error(f"{runner.binary}: no such file")
    try:  # children inherit it: a runaway allocation fails instead of exhausting the machine
        resource.setrlimit(resource.RLIMIT_AS, (MEMORY_LIMIT, MEMORY_LIMIT))
        resource.setrlimit(resource.RLIMIT_CORE, (0, 0))
    except (ValueError, OSError):
        pass
    out = Path(a.out).resolve() if a.out else Path(tempfile.mkdtemp(prefix="fuzz-config-"))
    cases_dir = out / "cases"
    if cases_dir.exists():
        shutil.rmtree(cases_dir)
    cases_dir.mkdir(parents=True)
    run_root = out / "runs-tmp"
    run_root.mkdir(exist_ok=True)
    started = time.monotonic()
    binary_mtime = runner.binary.stat().st_mtime

    bases = load_bases()
    keys = known_keys(bases)
    rng = random.Random(a.seed)
    cases = [build_case(cid, base, ops, cases_dir / cid)
             for cid, base, ops in plan_cases(bases, a.count, rng)]
    print(f"fuzz-config: {len(cases)} cases from {len(bases)} experiments in {cases_dir}",
          file=sys.stderr)

    def pool_map(fn, items, what):
        done, results = 0, []
        with concurrent.futures.ThreadPoolExecutor(max_workers=a.jobs) as pool:
            futures = [pool.submit(fn, it) for it in items]
            for f in concurrent.futures.as_completed(futures):
                results.append(f.result())
                done += 1
                if done % max(1, len(items) // 10) == 0 or done == len(items):
                    print(f"fuzz-config: {what} {done}/{len(items)} "
                          f"({time.monotonic() - started:.0f} s)", file=sys.stderr)
        return results

    # Check every case, then run the sample of those that passed.
    pool_map(lambda c: evaluate(c, runner, keys, run_root, a.run_seconds, False), cases, "checked")
    passed = [c for c in cases if c["check_class"] == CHECK_PASSED]
    sample = [] if a.check_only else list(passed)
    if a.max_runs and len(passed) > a.max_runs:
        sample = random.Random(a.seed + 1).sample(passed, a.max_runs)
    in_sample = {c["id"] for c in sample}
    for c in passed:
        if c["id"] not in in_sample:
            c["run_class"] = RUN_NOT_SAMPLED

    def do_run(c):
        cls, detail, rr, pre = run_case(c, runner, keys, run_root, a.run_seconds)
        c["run_class"], c["run_detail"], c["run"], c["check_sets"] = cls, detail, rr, pre
        return c

    pool_map(do_run, sample, "ran")

    # Every defect once more (a rebuilt binary may have fixed or changed it).
    defects = [c for c in cases if defect_class(c)]
    slow = (D_CHECK_TIMEOUT, D_RUN_TIMEOUT)  # not repeated: each costs a whole timeout

    def confirm(c):
        cls = defect_class(c)
        if cls in CHECK_CLASSES:
            r = runner(["check", c["exp"]], CHECK_SECONDS, c["dir"])
            again = classify_check(r, c, keys)
        else:
            again, _, r, _ = run_case(c, runner, keys, run_root, a.run_seconds)
        c["reproduced"] = again == cls
        if not c["reproduced"]:
            c["second_try"] = {"class": again, "output": clip(output(r), 600)}
        return c

    repeat = [c for c in defects if defect_class(c) not in slow]
    if repeat:
        pool_map(confirm, repeat, "confirmed")

    # A defect of several mutations: each mutation alone, to find the one that causes it.
    def reduce(c):
        cls = defect_class(c)
        for i, op in enumerate(c["ops"]):
            rid = f"{c['id']}-m{i}"
            sub = build_case(rid, next(b for b in bases if b["name"] == c["base"]), [op],
                             cases_dir / rid)
            evaluate(sub, runner, keys, run_root, a.run_seconds, cls in RUN_CLASSES)
            if defect_class(sub) == cls:
                c["reduced"] = sub
                return c
            shutil.rmtree(sub["dir"], ignore_errors=True)
        return c

    if not a.no_reduce:
        multi = [c for c in defects if len(c["ops"]) > 1 and defect_class(c) not in slow]
        if multi:
            pool_map(reduce, multi, "reduced")

    if not a.keep_all:
        keep = {c["id"] for c in defects}
        for c in cases:
            if c["id"] not in keep:
                shutil.rmtree(c["dir"], ignore_errors=True)
    shutil.rmtree(run_root, ignore_errors=True)
    elapsed = time.monotonic() - started

    # The report.
    counts = {}
    for cls in CHECK_CLASSES + RUN_CLASSES:
        counts[cls] = 0
    for c in cases:
        counts[c["check_class"]] += 1
        if c.get("run_class"):
            counts[c["run_class"]] += 1
    print(f"\nfuzz-config: {len(cases)} cases, seed {a.seed}, {elapsed:.0f} s, "
          f"{len(sample)} of {len(passed)} passing cases run ({a.run_seconds:g} s each at most)")
    if runner.binary.stat().st_mtime != binary_mtime:
        print("fuzz-config: note: the binary was rebuilt during the fuzz; defects were run "
              "again with the last one (see 'reproduced')")
    width = max(len(k) for k in counts)
    print(f"\n{'class'.ljust(width)}  count")
    for stage, classes in (("check", CHECK_CLASSES), ("run", RUN_CLASSES)):
        for cls in classes:
            print(f"{cls.ljust(width)}  {counts[cls]:5d}")
        print()
    by_kind = {}  # single-mutation cases: how each kind of mutation fared
    for c in cases:
        if len(c["ops"]) == 1:
            row = by_kind.setdefault(c["ops"][0][0], {})
            for cls in (c["check_class"], c.get("run_class")):
                if cls:
                    row[cls] = row.get(cls, 0) + 1
    short = {CHECK_REFUSED: "refused", CHECK_REFUSED_KEY: "key only", CHECK_PASSED: "passes",
             RUN_CONVERGED: "converged", RUN_NOT_CONVERGED: "not conv.",
             RUN_NOT_CONVERGED_NOTE: "not conv.+note", RUN_FAILED_NAMED: "failed, named"}
    cols = list(short) + ["DEFECT"]
    print("single-mutation cases by kind of mutation")
    print("kind".ljust(14) + "".join(short.get(c, c).rjust(15) for c in cols))
    for kind in sorted(by_kind):
        row = by_kind[kind]
        nd = sum(n for cls, n in row.items() if is_defect(cls))
        print(kind.ljust(14) + "".join(str(nd if c == "DEFECT" else row.get(c, 0)).rjust(15)
                                       for c in cols))
    print()
    groups = {}
    for c in defects:
        cls = defect_class(c)
        r = defect_result(c)
        groups.setdefault(signature(cls, r, c), []).append(c)
    print(f"{len(defects)} DEFECT case(s) in {len(groups)} group(s)\n")
    report = []
    for gi, (sig, members) in enumerate(sorted(groups.items(), key=lambda kv: -len(kv[1])), 1):
        print(f"=== group {gi}: {sig}  ({len(members)} case(s))")
        for c in sorted(members, key=lambda c: (len(c["ops"]), c["id"])):
            r = defect_result(c)
            cls = defect_class(c)
            entry = {"group": gi, "signature": sig, "id": c["id"], "class": cls,
                     "base": c["base"], "mutations": c["mutations"], "experiment": c["exp"],
                     "scene": c["scene"], "command": command_line(r), "exit": r["rc"],
                     "timeout": r["timeout"], "seconds": r["seconds"],
                     "output": clip(output(r), 3000), "reproduced": c.get("reproduced")}
            if c.get("run_detail"):
                entry["detail"] = c["run_detail"]
            if r.get("kept_out"):
                entry["run_out"] = r["kept_out"]
            if c.get("second_try"):
                entry["second_try"] = c["second_try"]
            print(f"--- {c['id']} (from config/{c['base']}.yaml) "
                  f"{'' if c.get('reproduced', True) else '[NOT REPRODUCED] '}")
            for m in c["mutations"]:
                print(f"    mutation: {m}")
            print(f"    files: {c['exp']}  {c['scene']}")
            print(f"    command: {entry['command']}")
            status = "timeout" if r["timeout"] else f"exit {r['rc']}"
            print(f"    {status} after {r['seconds']} s" +
                  (f"; {c['run_detail']}" if c.get("run_detail") else ""))
            for ln in clip(output(r), 800).splitlines():
                print(f"    | {ln}")
            if c.get("reduced"):
                s = c["reduced"]
                sr = defect_result(s)
                print(f"    reduced to one mutation: {s['id']}: {'; '.join(s['mutations'])}")
                print(f"    reduced command: {command_line(sr)}")
                entry["reduced"] = {"id": s["id"], "mutations": s["mutations"],
                                    "experiment": s["exp"], "scene": s["scene"],
                                    "command": command_line(sr),
                                    "output": clip(output(sr), 3000)}
            report.append(entry)
        print()
    if a.json:
        Path(a.json).write_text(json.dumps({
            "count": len(cases), "seed": a.seed, "seconds": round(elapsed, 1),
            "passed_check": len(passed), "ran": len(sample), "run_seconds": a.run_seconds,
            "binary": str(runner.binary), "out": str(out), "counts": counts,
            "single_mutation_by_kind": by_kind,
            "defects": len(defects), "groups": len(groups), "defect_cases": report,
            "cases": [case_line(c) for c in cases]},
            indent=2) + "\n", encoding="utf-8")
    print(f"cases kept in {cases_dir}")
    return 1 if defects else 0


if __name__ == "__main__":
    sys.exit(main())
