"""Offline study of the PNN's evaluation prediction accuracy (Sect. 2.2, Eq 4-10).

What it measures: the share of (decision, field player) pairs of evaluation matches
where the PNN's most probable action (argmax of Eq 8) is the action the player then
takes with the greedy policy, i.e. `mirosot eval`'s `prediction_accuracy`
(host_trainer.evaluation.evaluate.prediction_accuracy), for PNNs built in different ways inside
the paper's method: stored samples per class (FIFO when full), relabelling to the
action Q prefers, priors h_K (Eq 9) and losses l_K (Eq 10), sigma.

Steps:

1. `record`: play evaluation matches of a table file with the C engine
   (host_trainer.evaluation.evaluate.play_evaluation, one opponent, N matches of SECONDS, one
   seed each) and keep the decision logs (states s (N,4,6), valid, engine posteriors,
   actions) in an .npz per seed.
2. `study`: on those logs, for every PNN variant, two accuracies on the held-out
   seeds: `static` = argmax of the variant vs the logged actions (the policy kept as
   it played, with the table's PNN); `consistent` = argmax of the variant vs the greedy
   decision of the table's q with that same variant's posteriors
   (host_trainer.evaluation.float_policy.FloatPolicy; the teammates' posteriors enter Eq 12-13,
   so a different PNN also changes the decisions). The engine's own accuracy on the
   logs and the float PNN's on the table's samples are printed as the baseline.
   Variants: the table's samples as exported; those relabelled to the final greedy
   action (repeatedly, to a fixed point); samples drawn from the training seeds'
   decision stream (every decision offered, FIFO per class, i.e. `threshold` below
   every reward, a stride thinning the stream), relabelled or not; each with several
   sigmas and with/without the priors and losses.
3. `rewards` / `thresholds`: the decision stream of training trials (run_trial with the
   run's final shared q, lr = 0, near-greedy), with each decision's interval reward, and
   PNNs filled from it at several `pnn_add_threshold` values, scored as in `study`.
4. `strides`: TrainConfig.pnn_add_stride on the `rewards` stream (which records each
   row's decision tick): FIFO 64 per class of the rows of every S-th tick, scored at the
   end of every trial.
5. `export`: the table file with its PNN samples relabelled to the final greedy
   policy (optionally another sigma / neutral losses), for an end-to-end `mirosot eval`.

The state distribution is the one the table's team played; a variant that changes the
decisions also changes the states it would meet, which this offline study ignores.
"""

from __future__ import annotations

import argparse
import json
from collections.abc import Callable
from pathlib import Path

import numpy as np

from host_trainer.evaluation.float_policy import FixedLossPNN, FloatPolicy, pnn_from_tables
from host_trainer.method.pnn import N_ACTIONS, PNN, joint_states, states_from_joint
from sim.engine_team import decided_pairs


def record(tables_path: Path, opponent: str, matches: int, seconds: float, seeds: list[int],
           out_dir: Path) -> None:
    """Play and save one decision log per seed (see the module docstring)."""
    from host_trainer.evaluation.evaluate import play_evaluation

    tables = tables_path.read_bytes()
    out_dir.mkdir(parents=True, exist_ok=True)
    for seed in seeds:
        run = play_evaluation(tables, opponent, matches, seed, seconds)
        a = run.log.arrays()
        np.savez(out_dir / f"log_s{seed}.npz", **a)
        print(f"seed {seed}: engine accuracy {run.metrics['prediction_accuracy']:.4f}, "
              f"{len(run.log)} decisions", flush=True)


class _RecordingPNN(PNN):
    """A PNN that also keeps every (joint state, action, agent, reward) offered to `add`."""

    def __init__(self, *args: float) -> None:
        super().__init__(*args)
        self.stream: list[tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]] = []

    def add(self, x: np.ndarray, actions: np.ndarray, agents: np.ndarray, rewards: np.ndarray,
            threshold: float) -> int:
        self.stream.append((np.array(x), np.array(actions), np.array(agents),
                            np.array(rewards, dtype=np.float64)))
        return super().add(x, actions, agents, rewards, threshold)


def record_rewards(run_dir: Path, opponent: str, trials: int, temperature: float,
                   out: Path) -> None:
    """Play `trials` training trials (host_trainer.training.rollout.run_trial) of the run's final
    shared q with learning off (lr = 0) and near-greedy selection, and save the decision
    stream the PNN is offered in training: joint state, action, agent, interval reward."""
    import dataclasses

    import engine_c
    from host_trainer.tools.export import load_run
    from host_trainer.training import rollout
    from host_trainer.training.rollout import Learner, run_trial

    run = load_run(run_dir)
    cfg = dataclasses.replace(run.config, pnn_add_stride=1)  # the whole stream is offered
    learner = Learner(cfg)
    learner.fq.q[:] = run.shared_q[None]
    rec = _RecordingPNN(cfg.pnn_sigma, cfg.pnn_max_per_class, cfg.pnn_lambda1,
                        cfg.pnn_lambda2, cfg.pnn_loss_rate)
    rec.load_arrays(run.pnn.state_arrays())
    learner.pnn = rec
    engine = engine_c.Engine()
    rng = np.random.default_rng(12345)
    # the decision tick (within the trial) and the match of every offered row, in the
    # order of the rows `add` is given (rollout.pnn_offered is called just before it)
    where: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []
    offered = rollout.pnn_offered
    trial = [0]

    def recording_offered(closing: np.ndarray, decision_tick: np.ndarray,
                          stride: int) -> np.ndarray:
        offer = offered(closing, decision_tick, stride)
        m = np.nonzero(offer)[0]
        where.append((np.asarray(decision_tick)[offer], m, np.full(m.size, trial[0])))
        return offer

    rollout.pnn_offered = recording_offered  # type: ignore[assignment]
    try:
        for t in range(trials):
            trial[0] = t
            seeds = [1000 + 3 * t, 1001 + 3 * t, 1002 + 3 * t]
            st = run_trial(learner, engine, opponent, seeds, 0.0, temperature, rng)
            print(f"trial {t}: {st.decisions} decisions, {st.pnn_added} stored at threshold "
                  f"{cfg.pnn_add_threshold}", flush=True)
    finally:
        rollout.pnn_offered = offered  # type: ignore[assignment]
    x, a, ag, r = (np.concatenate([part[i] for part in rec.stream]) for i in range(4))
    tick, match, tr = (np.concatenate([part[i] for part in where]) for i in range(3))
    assert len(tick) == len(r)
    np.savez(out, x=x, action=a, agent=ag, reward=r, tick=tick, match=match, trial=tr)
    print(f"{out}: {len(r)} rows, reward mean {r.mean():.3f}, quantiles 10/50/90/99 "
          f"{np.round(np.percentile(r, [10, 50, 90, 99]), 3)}")


def threshold_study(tables_path: Path, stream_path: Path, test: list[Path],
                    thresholds: list[float], sigmas: list[float]) -> None:
    """PNNs filled from the reward stream at each threshold (FIFO 64 per class, the
    table's class counts, neutral or table losses), relabelled or not, on the test logs."""
    data = tables_path.read_bytes()
    policy = FloatPolicy.from_tables(data)
    base = pnn_from_tables(data)
    st = dict(np.load(stream_path))
    te = load_logs(test)
    for thr in thresholds:
        for sigma in sigmas:
            for lname, losses in (("h*l", base.losses()), ("h", np.ones(N_ACTIONS))):
                p = FixedLossPNN(sigma, 64, losses)
                stored = p.add(st["x"], st["action"], st["agent"], st["reward"], thr)
                p.class_count = base.class_count.copy()
                for name in ("stream", "stream+relabel"):
                    moved = relabel_fixed_point(policy, p) if name.endswith("relabel") else 0
                    row = {"variant": f"reward-{name}", "threshold": thr, "sigma": sigma,
                           "factors": lname, "offered_stored": stored, "moved": moved,
                           "samples": [int(v) for v in p.n], **accuracies(policy, p, te)}
                    print(json.dumps(row), flush=True)


def stride_study(tables_path: Path, stream_path: Path, test: list[Path], strides: list[int],
                 thresholds: list[float], sigmas: list[float], first_end: int,
                 reward_mean: np.ndarray | None = None) -> list[dict[str, object]]:
    """TrainConfig.pnn_add_stride on a training-like stream (`rewards`, with its decision
    ticks): for each stride S and threshold, the rows with (tick + agent) % S == 0 and
    reward >= threshold are offered in stream order to a FIFO of 64 per class; the PNN
    as it stands at the end of every trial from `first_end` on (each the final PNN of a
    run ending there) is scored on the test logs (static accuracy; the table's class
    counts, its losses or l = 1). Rows: mean / min / max over the end points, each end
    point's accuracy, the mean samples per class and their mean age per class (trials
    before the end point)."""
    data = tables_path.read_bytes()
    base = pnn_from_tables(data)
    st = dict(np.load(stream_path))
    if "tick" not in st:
        raise ValueError(f"{stream_path} has no decision ticks: record it with `rewards` again")
    te = load_logs(test)
    xe, _, ye = rows(te)
    trials = int(st["trial"].max()) + 1
    ends = list(range(first_end, trials))
    factor_sets: list[tuple[str, np.ndarray]] = [("h*l", base.losses()),
                                                 ("h", np.ones(N_ACTIONS))]
    if reward_mean is not None:
        from host_trainer.method.pnn import loss_from_reward

        factor_sets.append(("h*l(lambda2=0.1)", loss_from_reward(reward_mean, 1.0, 0.1)))
    results: list[dict[str, object]] = []
    for thr in thresholds:
        for stride in strides:
            offered = ((st["tick"] + st["agent"]) % stride == 0) & (st["reward"] >= thr)
            acc: dict[tuple[float, str], list[float]] = {}
            n_stored, ages = [], []
            t_of = st["trial"] + st["tick"] / (int(st["tick"].max()) + 1)  # in trials
            for end in ends:
                idx = np.flatnonzero(offered & (st["trial"] <= end))
                keep = np.sort(np.concatenate(
                    [idx[st["action"][idx] == c][-64:] for c in range(1, N_ACTIONS + 1)]))
                n_stored.append(np.bincount(st["action"][keep] - 1, minlength=N_ACTIONS))
                ages.append([float(end + 1 - t_of[keep][st["action"][keep] == c].mean())
                             if (st["action"][keep] == c).any() else np.nan
                             for c in range(1, N_ACTIONS + 1)])
                for sigma in sigmas:
                    for lname, losses in factor_sets:
                        p = FixedLossPNN(sigma, 64, losses)
                        p.add(st["x"][keep], st["action"][keep], st["agent"][keep],
                              np.zeros(keep.size), threshold=-np.inf)
                        p.class_count = base.class_count.copy()
                        acc.setdefault((sigma, lname), []).append(
                            float((p.predict(xe) == ye).mean()))
            ns = np.array(n_stored)
            for (sigma, lname), v in acc.items():
                row: dict[str, object] = {
                    "threshold": thr, "stride": stride, "sigma": sigma, "factors": lname,
                    "offered": int(offered.sum()), "ends": [ends[0], ends[-1]],
                    "samples_mean": [round(float(c), 1) for c in ns.mean(axis=0)],
                    "mean_age_trials": [round(float(c), 2) for c in np.nanmean(ages, axis=0)]
                    if not np.isnan(ages).all() else [],
                    "static_mean": round(float(np.mean(v)), 4),
                    "static_min": round(float(np.min(v)), 4),
                    "static_max": round(float(np.max(v)), 4),
                    "static": [round(a, 4) for a in v]}
                results.append(row)
                print(json.dumps(row), flush=True)
    return results


def load_logs(paths: list[Path]) -> dict[str, np.ndarray]:
    """Concatenate decision logs: states (N,4,6), valid (N,4), posteriors, actions."""
    parts = [dict(np.load(p)) for p in paths]
    return {k: np.concatenate([p[k] for p in parts]) for k in
            ("states", "valid", "posteriors", "actions")}


def engine_accuracy(log: dict[str, np.ndarray]) -> float:
    """The logged engine PNN's accuracy: argmax of its posteriors vs the action taken."""
    mask = decided_pairs(log)
    return float((np.argmax(log["posteriors"], -1)[mask] + 1 == log["actions"][mask]).mean())


def rows(log: dict[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(joint states (R,24), agent (R,), action (R,)) of the valid (decision, player) pairs
    in decision order."""
    x = joint_states(log["states"])
    mask = decided_pairs(log)
    agent = np.broadcast_to(np.arange(4), mask.shape)
    return x[mask], agent[mask], log["actions"][mask]


def with_pnn(policy: FloatPolicy, pnn: PNN) -> FloatPolicy:
    return FloatPolicy(policy.mf_a, policy.mf_b, policy.mf_c, policy.prune, policy.selection,
                       policy.consequents, policy.q, policy.n_joint_teammates, pnn)


def preferred_fn(policy: FloatPolicy) -> Callable[[np.ndarray, np.ndarray], np.ndarray]:
    """The greedy action of `policy` (with its PNN) for joint states x of agents `agent`:
    the `preferred` argument of PNN.relabel."""
    def preferred(x: np.ndarray, agent: np.ndarray) -> np.ndarray:
        s = states_from_joint(x, agent)
        acts = policy.decide(s)
        return acts[np.arange(len(agent)), agent]
    return preferred


def relabel_fixed_point(policy: FloatPolicy, pnn: PNN, rounds: int = 5) -> int:
    """Relabel `pnn` with the greedy policy that uses `pnn` itself until nothing moves."""
    return pnn.relabel_until_settled(preferred_fn(with_pnn(policy, pnn)), rounds)[0]


def copy_pnn(src: PNN, sigma: float | None = None, losses: np.ndarray | None = None,
             counts: np.ndarray | None = None) -> FixedLossPNN:
    out = FixedLossPNN(src.sigma if sigma is None else sigma, src.max_per_class,
                       src.losses() if losses is None else losses)
    out.samples = src.samples.copy()
    out.sample_agent = src.sample_agent.copy()
    out.serial = src.serial.copy()
    out.n = src.n.copy()
    out.next_serial = src.next_serial
    out.class_count = (src.class_count if counts is None else counts).copy()
    return out


def stream_pnn(x: np.ndarray, agent: np.ndarray, action: np.ndarray, sigma: float,
               losses: np.ndarray, stride: int) -> FixedLossPNN:
    """Every `stride`-th decision of the stream offered to the PNN (FIFO per class), the
    class counts from every decision (Eq 9)."""
    pnn = FixedLossPNN(sigma, 64, losses)
    sel = np.arange(0, len(action), stride)
    pnn.add(x[sel], action[sel], agent[sel], np.zeros(len(sel)), threshold=-np.inf)
    pnn.count_actions(action)
    return pnn


def accuracies(policy: FloatPolicy, pnn: PNN, log: dict[str, np.ndarray]) -> dict[str, float]:
    """static and consistent accuracy of `pnn` on `log` (module docstring)."""
    s = log["states"]
    mask = decided_pairs(log)
    x = joint_states(s)
    pred = pnn.predict(x.reshape(-1, x.shape[-1])).reshape(mask.shape)
    decided = with_pnn(policy, pnn).decide(s)
    return {"static": float((pred[mask] == log["actions"][mask]).mean()),
            "consistent": float((pred[mask] == decided[mask]).mean()),
            "policy_change": float((decided[mask] != log["actions"][mask]).mean())}


def ceiling(x: np.ndarray, y: np.ndarray, xq: np.ndarray, sigma: float, dims: slice,
            per_class: int, rng: np.random.Generator) -> np.ndarray:
    """Predictions of an unlimited PNN (up to `per_class` random samples of every class of
    the stream, equal priors, no losses) on the joint-state dimensions `dims`: not the
    engine's PNN (64 per class, 24 dims), a ceiling for the diagnosis."""
    classes = [c for c in range(1, N_ACTIONS + 1) if (y == c).any()]
    w = []
    for c in classes:
        idx = np.flatnonzero(y == c)
        w.append(x[rng.permutation(idx)[:per_class]][:, dims])
    pred = np.empty(len(xq), dtype=np.int64)
    for lo in range(0, len(xq), 256):
        q = xq[lo:lo + 256, dims]
        logf = []
        for wc in w:
            d2 = ((q[:, None, :] - wc[None]) ** 2).sum(-1) / (2.0 * sigma**2)
            m = d2.min(axis=1, keepdims=True)
            logf.append(np.log(np.exp(-(d2 - m)).mean(axis=1)) - m[:, 0])
        pred[lo:lo + 256] = np.array(classes)[np.argmax(np.stack(logf, 1), axis=1)]
    return pred


def study(tables_path: Path, train: list[Path], test: list[Path], sigmas: list[float],
          strides: list[int], out: Path | None, reward_mean: np.ndarray | None = None,
          ceiling_sigmas: tuple[float, ...] = ()) -> list[dict[str, object]]:
    data = tables_path.read_bytes()
    policy = FloatPolicy.from_tables(data)
    base = pnn_from_tables(data)
    tr, te = load_logs(train), load_logs(test)
    mask = decided_pairs(te)
    engine_acc = engine_accuracy(te)
    agree = float((policy.decide(te["states"])[mask] == te["actions"][mask]).mean())
    print(f"test pairs {int(mask.sum())}; engine accuracy {engine_acc:.4f}; float policy "
          f"agrees with the engine's actions on {agree:.4f}")
    xt, at, yt = rows(tr)
    freq = np.bincount(yt - 1, minlength=N_ACTIONS)
    te_freq = np.bincount(te["actions"][mask] - 1, minlength=N_ACTIONS)
    print(f"train pairs {len(yt)}; action shares train {np.round(freq / freq.sum(), 3)}, "
          f"test {np.round(te_freq / te_freq.sum(), 3)}")
    print(f"table samples per class {base.n}, priors {np.round(base.priors(), 3)}, "
          f"losses {np.round(base.losses(), 3)}")
    ones = np.ones(N_ACTIONS)
    results: list[dict[str, object]] = []
    factor_sets: list[tuple[str, np.ndarray, np.ndarray | None]] = [
        ("h*l", base.losses(), None), ("h", ones, None),
        ("none", ones, np.ones(N_ACTIONS, dtype=np.int64))]
    if reward_mean is not None:
        from host_trainer.method.pnn import loss_from_reward

        for l2 in (0.1, 0.01):
            factor_sets.append((f"h*l(lambda2={l2})", loss_from_reward(reward_mean, 1.0, l2),
                                None))

    def report(name: str, pnn: PNN, **extra: object) -> None:
        acc = accuracies(policy, pnn, te)
        row: dict[str, object] = {"variant": name, "sigma": round(pnn.sigma, 4),
                                  "samples": [int(v) for v in pnn.n], **extra, **acc}
        results.append(row)
        print(json.dumps(row), flush=True)

    report("table", base)
    relab = copy_pnn(base)
    moved = relabel_fixed_point(policy, relab)
    for sigma in sigmas:
        for lname, losses, counts in factor_sets:
            report("table", copy_pnn(base, sigma, losses, counts), factors=lname)
            p = copy_pnn(relab, sigma, losses, counts)
            m = relabel_fixed_point(policy, p)
            report("table+relabel", p, factors=lname, moved=moved + m)
    for stride in strides:
        for sigma in sigmas:
            for lname, losses, _counts in factor_sets[:2]:
                p = stream_pnn(xt, at, yt, sigma, losses, stride)
                report("stream", p, stride=stride, factors=lname)
                m = relabel_fixed_point(policy, p)
                report("stream+relabel", p, stride=stride, factors=lname, moved=m)
    xe, _, ye = rows(te)
    rng = np.random.default_rng(0)
    for sigma in ceiling_sigmas:
        for dname, dims in (("joint24", slice(0, 24)), ("own6", slice(0, 6))):
            pred = ceiling(xt, yt, xe, sigma, dims, 2000, rng)
            row = {"variant": f"ceiling-{dname}", "sigma": sigma,
                   "samples": "<=2000 per class", "static": float((pred == ye).mean())}
            results.append(row)
            print(json.dumps(row), flush=True)
    if out is not None:
        out.write_text(json.dumps(results, indent=1))
    return results


def export_relabelled(tables_path: Path, out: Path, sigma: float | None,
                      neutral_losses: bool, losses: list[float] | None = None,
                      relabel: bool = True) -> None:
    """The table file with its PNN samples relabelled to the final greedy policy (unless
    not `relabel`), optionally another sigma and losses (neutral 1 or given)."""
    from engine_c.tables import build_tables, read_tables

    data = tables_path.read_bytes()
    t = read_tables(data)
    policy = FloatPolicy.from_tables(data)
    given = np.asarray(losses, dtype=np.float64) if losses is not None else None
    pnn = copy_pnn(pnn_from_tables(data), sigma,
                   np.ones(N_ACTIONS) if neutral_losses else given)
    moved = relabel_fixed_point(policy, pnn) if relabel else 0
    params = t.params_raw / 65536.0
    if sigma is not None:
        from engine_c.tables import PARAM_INDEX

        params = params.copy()
        params[PARAM_INDEX["pnn_sigma"]] = sigma
    assert t.q_values is not None
    new = build_tables(t.consequents, mf_a=t.mf_a, mf_b=t.mf_b, mf_c=t.mf_c, params=params,
                       q_values=t.q_values.reshape(729, -1),
                       n_joint_teammates=t.n_joint_teammates, pnn_samples=pnn.stored(),
                       pnn_class_counts=[int(v) for v in pnn.class_count],
                       pnn_losses=[float(v) for v in pnn.losses()],
                       pnn_max_per_class=t.pnn_max_per_class)
    out.write_bytes(new)
    print(f"{out}: {moved} samples moved, samples per class {pnn.n}")


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    r = sub.add_parser("record")
    r.add_argument("--tables", type=Path, required=True)
    r.add_argument("--opponent", default="tier3")
    r.add_argument("--matches", type=int, default=4)
    r.add_argument("--seconds", type=float, default=60.0)
    r.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    r.add_argument("--out", type=Path, required=True)
    s = sub.add_parser("study")
    s.add_argument("--tables", type=Path, required=True)
    s.add_argument("--train", type=Path, nargs="+", required=True)
    s.add_argument("--test", type=Path, nargs="+", required=True)
    s.add_argument("--sigmas", type=float, nargs="+", default=[0.1, 0.2, 0.3, 0.5])
    s.add_argument("--strides", type=int, nargs="+", default=[1, 7])
    s.add_argument("--json", type=Path, default=None)
    s.add_argument("--run", type=Path, default=None,
                   help="run directory: its reward means give the lambda2 loss variants")
    s.add_argument("--ceiling-sigmas", type=float, nargs="*", default=[])
    w = sub.add_parser("rewards")
    w.add_argument("--run", type=Path, required=True)
    w.add_argument("--opponent", default="tier3")
    w.add_argument("--trials", type=int, default=4)
    w.add_argument("--temperature", type=float, default=1e-4)
    w.add_argument("--out", type=Path, required=True)
    th = sub.add_parser("thresholds")
    th.add_argument("--tables", type=Path, required=True)
    th.add_argument("--stream", type=Path, required=True)
    th.add_argument("--test", type=Path, nargs="+", required=True)
    th.add_argument("--thresholds", type=float, nargs="+", default=[2.0, 1.0, 0.0, -1e9])
    th.add_argument("--sigmas", type=float, nargs="+", default=[0.1, 0.3])
    sd = sub.add_parser("strides")
    sd.add_argument("--tables", type=Path, required=True)
    sd.add_argument("--stream", type=Path, required=True)
    sd.add_argument("--test", type=Path, nargs="+", required=True)
    sd.add_argument("--strides", type=int, nargs="+", default=[1, 5, 10, 20])
    sd.add_argument("--thresholds", type=float, nargs="+", default=[2.0, -1e9])
    sd.add_argument("--sigmas", type=float, nargs="+", default=[0.1, 0.2, 0.3])
    sd.add_argument("--first-end", type=int, default=3,
                    help="score the PNN at the end of every trial from this one on")
    sd.add_argument("--run", type=Path, default=None,
                    help="run directory: its reward means give the lambda2 = 0.1 losses")
    sd.add_argument("--json", type=Path, default=None)
    e = sub.add_parser("export")
    e.add_argument("--tables", type=Path, required=True)
    e.add_argument("--out", type=Path, required=True)
    e.add_argument("--sigma", type=float, default=None)
    e.add_argument("--neutral-losses", action="store_true")
    e.add_argument("--losses", type=float, nargs=6, default=None)
    e.add_argument("--no-relabel", action="store_true")
    a = ap.parse_args(argv)
    if a.cmd == "record":
        record(a.tables, a.opponent, a.matches, a.seconds, a.seeds, a.out)
    elif a.cmd == "rewards":
        record_rewards(a.run, a.opponent, a.trials, a.temperature, a.out)
    elif a.cmd == "thresholds":
        threshold_study(a.tables, a.stream, a.test, a.thresholds, a.sigmas)
    elif a.cmd == "strides":
        rm = None
        if a.run is not None:
            from host_trainer.tools.export import load_run

            rm = load_run(a.run).pnn.reward_mean
        res = stride_study(a.tables, a.stream, a.test, a.strides, a.thresholds, a.sigmas,
                           a.first_end, rm)
        if a.json is not None:
            a.json.write_text(json.dumps(res, indent=1))
    elif a.cmd == "study":
        rm = None
        if a.run is not None:
            from host_trainer.tools.export import load_run

            rm = load_run(a.run).pnn.reward_mean
        study(a.tables, a.train, a.test, a.sigmas, a.strides, a.json, rm,
              tuple(a.ceiling_sigmas))
    else:
        export_relabelled(a.tables, a.out, a.sigma, a.neutral_losses, a.losses,
                          not a.no_relabel)


if __name__ == "__main__":
    main()
