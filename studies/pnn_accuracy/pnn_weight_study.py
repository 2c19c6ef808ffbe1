"""Offline study (no tests of its own): a PNN with a diagonal smoothing matrix, weight w
on the 18 other-agent dims of the joint state.

distance^2 = sum_own6 d^2 + w * sum_other18 d^2; f_K = mean_j exp(-d2_j / 2 sigma^2) (Eq 4-7);
prediction = argmax_K h_K f_K with h_K equal or the Eq 9 class frequencies of the training
pairs (losses l = 1). Static accuracy vs the logged actions of the test pairs.
Samples per class n: (a) random (3 draws), (b) time-spread: every S-th training pair in
decision order offered to a FIFO of n per class (pnn_study.stream_pnn's rule).
Not the engine's PNN (which weighs all 24 components alike): the question it answers is
how far such a weighting would take the prediction accuracy (benchmarks/pnn.md, "Weighting
the own state"). Logs: `python -m studies.pnn_accuracy.pnn_study record ...`.
Run (from the repository root):
    python -m studies.pnn_accuracy.pnn_weight_study --train L0.npz L1.npz --test L2.npz --out R.json
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from host_trainer.method.pnn import N_ACTIONS
from studies.pnn_accuracy.pnn_study import engine_accuracy, load_logs, rows

WS = [1.0, 0.5, 0.25, 0.1, 0.05, 0.0]
SIGMAS = [0.03, 0.05, 0.1, 0.2, 0.3]


def fifo_select(y: np.ndarray, n: int, stride: int) -> np.ndarray:
    """Indices kept by a FIFO of n per class fed every stride-th pair in order."""
    sel = np.arange(0, len(y), stride)
    keep = [sel[y[sel] == c][-n:] for c in range(1, N_ACTIONS + 1)]
    return np.sort(np.concatenate(keep))


def random_select(y: np.ndarray, n: int, rng: np.random.Generator) -> np.ndarray:
    keep = [rng.permutation(np.flatnonzero(y == c))[:n] for c in range(1, N_ACTIONS + 1)]
    return np.sort(np.concatenate(keep))


def score(xs: np.ndarray, ys: np.ndarray, xe: np.ndarray, ye: np.ndarray,
          priors: dict[str, np.ndarray], chunk: int = 1024) -> dict[tuple, float]:
    """Accuracy for every (w, sigma, prior name)."""
    classes = [c for c in range(1, N_ACTIONS + 1) if (ys == c).any()]
    correct: dict[tuple, int] = {}
    for lo in range(0, len(xe), chunk):
        q = xe[lo:lo + chunk]
        yq = ye[lo:lo + chunk]
        d_own, d_oth = [], []
        for c in classes:
            wc = xs[ys == c]
            diff = q[:, None, :] - wc[None]
            sq = diff * diff
            d_own.append(sq[..., :6].sum(-1))
            d_oth.append(sq[..., 6:].sum(-1))
        for w in WS:
            d2 = [a + w * b for a, b in zip(d_own, d_oth, strict=True)]
            for sigma in SIGMAS:
                s2 = 2.0 * sigma * sigma
                # log f_K with a per-row shift (the engine's shift; cancels in Eq 8)
                m = np.min([d.min(axis=1) for d in d2], axis=0)
                with np.errstate(divide="ignore"):
                    logf = np.stack([np.log(np.exp(-(d - m[:, None]) / s2).mean(axis=1))
                                     for d in d2], axis=1)
                for pname, h in priors.items():
                    hk = np.array([h[c - 1] for c in classes])
                    with np.errstate(divide="ignore"):
                        lp = logf + np.log(hk)[None]
                    pred = np.array(classes)[np.argmax(lp, axis=1)]
                    key = (w, sigma, pname)
                    correct[key] = correct.get(key, 0) + int((pred == yq).sum())
    return {k: v / len(xe) for k, v in correct.items()}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--train", type=Path, nargs="+", required=True)
    ap.add_argument("--test", type=Path, nargs="+", required=True)
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--ns", type=int, nargs="+", default=[64, 128, 256])
    ap.add_argument("--strides", type=int, nargs="*", default=[1, 10, 40, 100, 400])
    ap.add_argument("--draws", type=int, default=3)
    ap.add_argument("--chunk", type=int, default=1024)
    a = ap.parse_args()
    tr, te = load_logs(a.train), load_logs(a.test)
    xt, _, yt = rows(tr)
    xe, _, ye = rows(te)
    xt, xe = np.clip(xt, 0.0, 1.0), np.clip(xe, 0.0, 1.0)  # the engine's unit clamp
    freq = np.bincount(yt - 1, minlength=N_ACTIONS)
    tfreq = np.bincount(ye - 1, minlength=N_ACTIONS)
    major = int(np.argmax(freq)) + 1
    base = float((ye == major).mean())
    priors = {"equal": np.ones(N_ACTIONS), "h": freq / freq.sum()}
    meta = {"train": [str(p) for p in a.train], "test": [str(p) for p in a.test],
            "train_pairs": int(len(yt)), "test_pairs": int(len(ye)),
            "train_shares": [round(float(v), 4) for v in freq / freq.sum()],
            "test_shares": [round(float(v), 4) for v in tfreq / tfreq.sum()],
            "majority_class": major, "majority_baseline": base,
            "engine_accuracy_test": engine_accuracy(te)}
    print(json.dumps(meta), flush=True)
    results: list[dict[str, object]] = []
    a.out.write_text(json.dumps({"meta": meta, "results": results}, indent=0))
    t0 = time.time()
    for n in a.ns:
        sets = [(f"random{d}", random_select(yt, n, np.random.default_rng(d)))
                for d in range(a.draws)]
        sets += [(f"stride{s}", fifo_select(yt, n, s)) for s in a.strides]
        for name, idx in sets:
            acc = score(xt[idx], yt[idx], xe, ye, priors, a.chunk)
            counts = [int(v) for v in np.bincount(yt[idx] - 1, minlength=N_ACTIONS)]
            span = [int(idx.min()), int(idx.max())]
            for (w, sigma, pname), v in acc.items():
                results.append({"n": n, "selection": name, "w": w, "sigma": sigma,
                                "priors": pname, "acc": round(v, 4), "samples": counts,
                                "index_span": span})
            best = max(acc.items(), key=lambda kv: kv[1])
            print(f"n={n} {name} samples={counts} best {best[0]} {best[1]:.4f} "
                  f"({time.time() - t0:.0f} s)", flush=True)
            a.out.write_text(json.dumps({"meta": meta, "results": results}, indent=0))  # partial


if __name__ == "__main__":
    main()
