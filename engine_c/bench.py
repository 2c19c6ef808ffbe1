"""``mirosot bench engine``: the engine's speed, and the same 729-rule inference in the
libraries a user might pick instead.

Measured quantities (microseconds):
- c_step_us_p50 / p99: one whole-team ``mirosot_engine_step``, timed alone inside C
  (engine_c/bench/bench_loop.c) over a seeded sequence of in-field play frames; every
  K-th frame is a decision frame (roles, features, PNN, policy), the others only run
  the skills, so p99 is the decision frames' cost. Each frame's time is the minimum
  over the repetitions (preemption by other processes removed); the plain p99 over
  all repetitions is reported as c_step_us_p99_raw.
- py_step_us_p50: one ``Engine.step`` from Python (quantisation and the cffi call).
- golden_step_us_p50: one ``GoldenEngine.step``.
- fis_us_p50: one complete 729-rule inference (``fis_infer_full``: 18 memberships, 729
  products, Eq 15; no pruning) timed in C over batches of calls.
- noop_call_us: an empty cffi call from Python, the floor of any Python call.
Each with the compact (greedy consequents) and the full tables (joint q values for 3
teammates, 6^4 per rule, and 64 PNN samples per class). Baselines on the same
6-input, 729-rule bell / product / zero-order Sugeno system: simpful, scikit-fuzzy's
control API (Mamdani-only: singleton outputs as narrow triangles, product AND,
centroid; repetitions capped; timed on the first 81 rules because its ControlSystem
does not build 729 rules in benchmark time, see SKFUZZY_RULES), plain numpy, and a
naive double-precision C loop.
"""

from __future__ import annotations

import contextlib
import io
import math
import platform
import time
from collections.abc import Callable
from typing import Any

import numpy as np

N_FRAMES = 240


def _bench_module() -> Any:
    try:
        import engine_c._bench as mod
    except ImportError:
        # engine_c/bench/ holds the C side; it is a plain folder beside this module
        import importlib.util
        from pathlib import Path

        path = Path(__file__).resolve().parent / "bench" / "build_bench.py"
        spec = importlib.util.spec_from_file_location("_mirosot_build_bench", path)
        assert spec is not None and spec.loader is not None
        builder = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(builder)
        builder.build()
        import engine_c._bench as mod
    return mod


def compact_tables() -> bytes:
    """The compact form: the default rule base's greedy consequents and parameters only
    (no q values, no PNN), the smallest table that plays."""
    import engine_c
    from engine_c.tables import build_tables, read_tables

    base = read_tables(engine_c.default_tables())
    return build_tables(base.consequents, mf_a=base.mf_a, mf_b=base.mf_b, mf_c=base.mf_c,
                        params=base.params)


def full_tables(seed: int = 7, rule_prune: float | None = None) -> bytes:
    """The full form: the default rule base plus joint q values for 3 teammates and a full
    PNN (64 samples per class); rule_prune None keeps the table default (0.001)."""
    import engine_c
    from engine_c.tables import build_tables, read_tables

    rng = np.random.default_rng(seed)
    base = read_tables(engine_c.default_tables())
    return build_tables(
        base.consequents,
        q_values=rng.normal(0.0, 2.0, size=(729, 6**4)),
        n_joint_teammates=3,
        pnn_samples=[rng.uniform(0, 1, size=(64, 24)) for _ in range(6)],
        pnn_class_counts=[int(c) for c in rng.integers(100, 1000, 6)],
        pnn_losses=[1.0] * 6,
        params=None if rule_prune is None else {"rule_prune": rule_prune},
    )


def prune_agreement(frames: list, prunes: tuple[float, ...]) -> dict[str, float]:
    """Share of field-player decisions (decision frames only) equal to the unpruned
    engine's, for each pruning threshold of the full tables."""
    import engine_c

    def decisions(data: bytes) -> np.ndarray:
        e = engine_c.Engine(data)
        period = int(e._engine.period)
        out = []
        for i, f in enumerate(frames):
            e.step(*f, "play")
            if i % period == 0:
                out.append(e.last_actions[1:].copy())
        return np.array(out)

    ref = decisions(full_tables(rule_prune=0.0))
    return {f"decision_agreement_prune_{p:g}": float((decisions(full_tables(rule_prune=p))
                                                      == ref).mean()) for p in prunes}


def play_frames(n: int = N_FRAMES, seed: int = 11) -> list[tuple[tuple, np.ndarray, np.ndarray]]:
    """Seeded in-field play: every robot seen, the ball rolling and bouncing off the walls."""
    rng = np.random.default_rng(seed)
    ours = np.column_stack([np.ones(5), rng.uniform(-1000, 1000, 5), rng.uniform(-800, 800, 5),
                            rng.uniform(-math.pi, math.pi, 5)])
    ours[0, 1:3] = (-1050.0, 0.0)
    theirs = np.column_stack([np.ones(5), rng.uniform(-1000, 1000, 5),
                              rng.uniform(-800, 800, 5), rng.uniform(-math.pi, math.pi, 5)])
    ball, vel = np.array([0.0, 0.0]), rng.uniform(-25, 25, 2)
    out = []
    for _ in range(n):
        ball = ball + vel
        for k, lim in ((0, 1080.0), (1, 880.0)):
            if abs(ball[k]) > lim:
                vel[k] = -vel[k]
                ball[k] = math.copysign(lim, ball[k])
        ours[1:, 1:3] += rng.normal(0, 4, (4, 2))
        theirs[:, 1:3] += rng.normal(0, 4, (5, 2))
        out.append(((1.0, float(ball[0]), float(ball[1])), ours.copy(), theirs.copy()))
    return out


def _pct(values: np.ndarray, q: float) -> float:
    return float(np.percentile(values, q))


def _time_calls(fn: Callable[[], Any], reps: int) -> np.ndarray:
    """Per-call times (us) of reps calls, each timed alone."""
    out = np.empty(reps)
    clock = time.perf_counter_ns
    for i in range(reps):
        t0 = clock()
        fn()
        out[i] = (clock() - t0) / 1000.0
    return out


class _CSide:
    """Tables, engine and frames in the _bench module's own cffi types."""

    def __init__(self, mod: Any, data: bytes, frames: list) -> None:
        from engine_c import quantize_frame

        ffi, lib = mod.ffi, mod.lib
        self.mod, self.data = mod, data
        self.buf = ffi.from_buffer("uint8_t[]", data)
        self.t = ffi.new("mirosot_tables_t *")
        if lib.mirosot_tables_load(self.t, self.buf, len(data)) != 0:
            raise RuntimeError("bench tables refused")
        self.e = ffi.new("engine_t *")
        self.frames = ffi.new("mirosot_frame_t[]", len(frames))
        words = np.frombuffer(ffi.buffer(self.frames), dtype=np.int32).reshape(len(frames), -1)
        for i, (b, o, th) in enumerate(frames):
            words[i] = quantize_frame(b, o, th, "play", i + 1).astype(np.uint32).view(np.int32)

    def steps_us(self, reps: int) -> np.ndarray:
        n = len(self.frames)
        out = self.mod.ffi.new("int64_t[]", n * reps)
        rc = self.mod.lib.bench_step(self.t, self.e, self.frames, n, reps, out)
        if rc != 0:
            raise RuntimeError(f"bench_step failed ({rc})")
        return np.frombuffer(self.mod.ffi.buffer(out), dtype=np.int64) / 1000.0

    def fis_us(self, states: np.ndarray, samples: int, inner: int) -> np.ndarray:
        ffi = self.mod.ffi
        s = np.ascontiguousarray(np.round(states * 65536).astype(np.int32))
        out = ffi.new("int64_t[]", samples)
        self.mod.lib.bench_fis(self.t, ffi.cast("q16_t *", ffi.from_buffer(s)), len(states),
                               samples, inner, out)
        return np.frombuffer(ffi.buffer(out), dtype=np.int64) / 1000.0


def _fis_system(data: bytes) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    from engine_c.tables import read_tables

    t = read_tables(data)
    return t.mf_a, t.mf_b.astype(float), t.mf_c, t.consequents.astype(float)


def numpy_infer(s: np.ndarray, a: np.ndarray, b: np.ndarray, c: np.ndarray,
                cons: np.ndarray) -> float:
    """The 729-rule bell / product / Sugeno inference in plain numpy (one state)."""
    mu = 1.0 / (1.0 + np.abs((s[:, None] - c) / a) ** (2 * b))  # (6, 3)
    w = mu[0]
    for i in range(1, 6):
        w = np.multiply.outer(w, mu[i]).reshape(-1)  # rule j = t1*243 + ... + t6
    return float(w @ cons / w.sum())


def _simpful_system(a: np.ndarray, b: np.ndarray, c: np.ndarray, cons: np.ndarray) -> Any:
    import simpful as sf

    class BellMF(sf.MF_object):
        def __init__(self, a_: float, b_: float, c_: float) -> None:
            self.a, self.b, self.c = a_, b_, c_

        def _execute(self, x: float) -> float:
            return 1.0 / (1.0 + abs((x - self.c) / self.a) ** (2 * self.b))

    fs = sf.FuzzySystem(operators=["AND_PRODUCT"], show_banner=False, verbose=False)
    terms = ("S", "M", "B")
    for i in range(6):
        sets = [sf.FuzzySet(function=BellMF(a[i, k], b[i, k], c[i, k]), term=terms[k])
                for k in range(3)]
        lv = sf.LinguisticVariable(sets, universe_of_discourse=[0, 1])
        fs.add_linguistic_variable(f"s{i + 1}", lv)
    for k in range(1, 7):
        fs.set_crisp_output_value(f"a{k}", float(k))
    rules = []
    for j in range(729):
        digits = [(j // 3 ** (5 - i)) % 3 for i in range(6)]
        cond = " AND ".join(f"(s{i + 1} IS {terms[d]})" for i, d in enumerate(digits))
        rules.append(f"IF {cond} THEN (action IS a{int(cons[j])})")
    fs.add_rules(rules)
    return fs


def _skfuzzy_system(a: np.ndarray, b: np.ndarray, c: np.ndarray, cons: np.ndarray,
                    n_rules: int = 729) -> Any:
    import skfuzzy as fuzz
    from skfuzzy import control as ctrl

    u = np.linspace(0.0, 1.0, 101)
    ins = []
    for i in range(6):
        v = ctrl.Antecedent(u, f"s{i + 1}")
        for k, name in enumerate(("S", "M", "B")):
            v[name] = fuzz.gbellmf(u, a[i, k], b[i, k], c[i, k])
        ins.append(v)
    out_u = np.linspace(0.5, 6.5, 601)
    act = ctrl.Consequent(out_u, "action", defuzzify_method="centroid")
    for k in range(1, 7):  # Sugeno singletons as narrow triangles
        act[f"a{k}"] = fuzz.trimf(out_u, [k - 0.01, k, k + 0.01])
    rules = []
    for j in range(n_rules):
        digits = [(j // 3 ** (5 - i)) % 3 for i in range(6)]
        ante = ins[0][("S", "M", "B")[digits[0]]]
        for i in range(1, 6):
            ante = ante & ins[i][("S", "M", "B")[digits[i]]]
        rules.append(ctrl.Rule(ante, act[f"a{int(cons[j])}"], and_func=np.multiply))
    return ctrl.ControlSystemSimulation(ctrl.ControlSystem(rules))


SKFUZZY_BUDGET_S = 240.0
# skfuzzy's ControlSystem construction grows about as n^2.5 with the rule count (measured
# here: 0.7 s for 27 rules, 8.6 s for 81, 137 s for 243), so 729 rules do not build in a
# benchmark's time: it is timed on the first SKFUZZY_RULES rules (all six inputs).
SKFUZZY_RULES = 81


def skfuzzy_child(states_json: str) -> None:
    """Run in a child process: build the skfuzzy system, time its inferences, print JSON."""
    import json

    import engine_c

    a, b, c, cons = _fis_system(engine_c.default_tables())
    t0 = time.perf_counter()
    sim = _skfuzzy_system(a, b, c, cons, SKFUZZY_RULES)
    build_s = time.perf_counter() - t0
    times = []
    for s in json.loads(states_json):
        for i in range(6):
            sim.input[f"s{i + 1}"] = float(s[i])
        t0 = time.perf_counter()
        sim.compute()
        times.append((time.perf_counter() - t0) * 1e6)
    print(json.dumps({"skfuzzy_fis_us_p50": float(np.median(times)), "skfuzzy_reps": len(times),
                      "skfuzzy_build_s": build_s, "skfuzzy_rules": SKFUZZY_RULES}))


def _skfuzzy_in_child(states: np.ndarray, budget_s: float) -> dict[str, Any]:
    """scikit-fuzzy's control API is slow to build for 729 rules: it runs in a child
    process with a time budget, so a slow machine reports a timeout, not a hang."""
    import json
    import os
    import subprocess
    import sys
    from pathlib import Path

    root = str(Path(__file__).resolve().parent.parent)  # engine_c importable in the child
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(
        p for p in (root, os.environ.get("PYTHONPATH", "")) if p))
    code = ("import sys; from engine_c.bench import skfuzzy_child; "
            "skfuzzy_child(sys.argv[1])")
    try:
        r = subprocess.run([sys.executable, "-c", code, json.dumps(states.tolist())],
                           capture_output=True, text=True, timeout=budget_s, env=env)
    except subprocess.TimeoutExpired:
        return {"skfuzzy_fis_us_p50": None,
                "skfuzzy_note": f"not finished within the {budget_s:.0f} s budget"}
    if r.returncode != 0:
        return {"skfuzzy_fis_us_p50": None, "skfuzzy_note": r.stderr.strip()[-300:]}
    return json.loads(r.stdout.strip().splitlines()[-1])


def baselines(data: bytes, mod: Any, states: np.ndarray, quick: bool) -> dict[str, Any]:
    a, b, c, cons = _fis_system(data)
    out: dict[str, Any] = {}
    out["numpy_fis_us_p50"] = _pct(
        np.concatenate([_time_calls(lambda s=s: numpy_infer(s, a, b, c, cons), 1)
                        for s in states[:200]]), 50)
    ffi = mod.ffi
    arrs = [np.ascontiguousarray(x.reshape(-1), dtype=np.float64) for x in (states, a, b, c)]
    cons_d = np.ascontiguousarray(cons, dtype=np.float64)
    t_out, sink = ffi.new("int64_t[]", 200), ffi.new("double *")
    ptr = [ffi.cast("double *", ffi.from_buffer(x)) for x in arrs + [cons_d]]
    mod.lib.bench_naive(ptr[0], len(states), ptr[1], ptr[2], ptr[3], ptr[4], 200, 20, t_out, sink)
    out["naive_c_double_fis_us_p50"] = _pct(np.frombuffer(ffi.buffer(t_out), np.int64) / 1000, 50)
    try:
        with contextlib.redirect_stdout(io.StringIO()):  # simpful prints on stdout
            fs = _simpful_system(a, b, c, cons)

        def simpful_once(s: np.ndarray) -> float:
            for i in range(6):
                fs.set_variable(f"s{i + 1}", float(s[i]))
            with contextlib.redirect_stdout(io.StringIO()):
                return fs.Sugeno_inference(["action"])["action"]

        reps = 3 if quick else 10
        out["simpful_fis_us_p50"] = _pct(np.concatenate(
            [_time_calls(lambda s=s: simpful_once(s), 1) for s in states[:reps]]), 50)
        out["simpful_reps"] = reps
    except ImportError as err:
        out["simpful_fis_us_p50"] = None
        out["simpful_error"] = str(err)
    out.update(_skfuzzy_in_child(states[: (1 if quick else 3)], budget_s=SKFUZZY_BUDGET_S))
    return out


def run(quick: bool = False) -> dict[str, Any]:
    import engine_c

    mod = _bench_module()
    frames = play_frames(80 if quick else N_FRAMES)
    rng = np.random.default_rng(3)
    states = rng.uniform(0, 1, size=(1000, 6))
    result: dict[str, Any] = {
        "machine": f"{platform.machine()} {platform.processor() or ''}".strip(),
        "python": platform.python_version(),
        "frames": len(frames),
        "clock_overhead_ns": float(mod.lib.bench_clock_overhead_ns(100000)),
    }
    noop = mod.lib.bench_noop
    result["noop_call_us"] = _pct(_time_calls(noop, 20000), 50)
    configs = [("compact", compact_tables()), ("full", full_tables()),
               ("full_prune_0.01", full_tables(rule_prune=0.01))]
    for name, data in configs:
        c = _CSide(mod, data, frames)
        raw = c.steps_us(5 if quick else 20).reshape(-1, len(frames))
        # each frame's time is its minimum over the repetitions: on a shared machine the
        # other processes' preemptions (milliseconds) would otherwise make the tail
        per_frame = raw.min(axis=0)
        period = int(round(engine_c.Engine(data)._engine.period))
        dec = per_frame[::period]  # frames 1, 1 + K, ...: the decision frames
        result[f"c_step_us_p50_{name}"] = _pct(per_frame, 50)
        result[f"c_step_us_p99_{name}"] = _pct(per_frame, 99)
        result[f"c_step_us_max_{name}"] = float(per_frame.max())
        result[f"c_step_us_p99_raw_{name}"] = _pct(raw, 99)
        result[f"c_decision_step_us_p50_{name}"] = _pct(dec, 50)
        if name == "full_prune_0.01":
            continue  # only the step differs from the full tables'
        result[f"fis_us_p50_{name}"] = _pct(c.fis_us(states, 200, 50), 50)
        e = engine_c.Engine(data)
        py = np.concatenate([_time_calls(lambda f=f, e=e: e.step(*f, "play"), 1)
                             for _ in range(2 if quick else 5) for f in frames])
        result[f"py_step_us_p50_{name}"] = _pct(py, 50)
        result[f"py_step_us_p99_{name}"] = _pct(py, 99)
        g = engine_c.GoldenEngine(data)
        n_golden = 6 if name == "full" else (12 if quick else 30)
        gold = np.concatenate([_time_calls(lambda f=f, g=g: g.step(*f, "play"), 1)
                               for f in frames[:n_golden]])
        result[f"golden_step_us_p50_{name}"] = _pct(gold, 50)
    # the plain names of the issue are the full tables' numbers
    for key in ("c_step_us_p50", "c_step_us_p99", "py_step_us_p50", "golden_step_us_p50",
                "fis_us_p50"):
        result[key] = result[f"{key}_full"]
    result.update(prune_agreement(frames, (0.001, 0.01)))
    result.update(baselines(engine_c.default_tables(), mod, states, quick))
    return result
