"""Write examples/sample_frames.txt (a short seeded match-like sequence) and
examples/sample_frames.expected (what the engine answers, from the Python wrapper).

Run from the repo root after an engine change:
``.venv/bin/python engine_c/examples/make_sample.py``.
``make -C engine_c check`` then proves the plain C build answers the same.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
FRAMES = HERE / "sample_frames.txt"
EXPECTED = HERE / "sample_frames.expected"


def sample_frames() -> list[list[float]]:
    """Rows: counter, game state, ball (3), ours (5 x 4), theirs (5 x 4)."""
    rng = np.random.default_rng(2024)
    ours = np.array([[1, -1050, 0, 1.5708], [1, -400, 200, 0], [1, -400, -200, 0],
                     [1, -200, 0, 0], [1, -700, 0, 0]], float)
    theirs = np.array([[1, 1050, 0, -1.5708], [1, 400, 200, math.pi], [1, 400, -200, math.pi],
                       [1, 200, 0, math.pi], [1, 700, 0, math.pi]], float)
    states = [2] * 5 + [1] * 40 + [9] * 5 + [1] * 10 + [0] * 2 + [17] + [1] * 5
    rows, counter, ball = [], 100, np.array([0.0, 0.0])
    vel = np.array([12.0, -4.0])  # mm per frame
    for k, gs in enumerate(states):
        ours[1:, 1:3] += rng.normal(0, 3, (4, 2))
        theirs[1:, 1:3] += rng.normal(0, 3, (4, 2))
        if gs == 1:
            ball = ball + vel
        seen_ball = 0.0 if k in (20, 21) else 1.0  # two frames without the ball
        counter += 3 if k == 30 else 1  # one dropped pair of frames
        o, t = ours.copy(), theirs.copy()
        if k == 25:
            o[3, 0] = 0.0  # robot 3 unseen
        if k == 26:
            t[2, 1] = math.nan  # a broken detection: unseen
        rows.append([counter, gs, seen_ball, *ball, *o.reshape(-1), *t.reshape(-1)])
    return rows


def fmt(v: float) -> str:
    return "nan" if math.isnan(v) else repr(float(v)) if v != int(v) else str(int(v))


def expected_lines(frames_path: Path, tables: bytes | None = None) -> list[str]:
    """The engine's answer to a frames file, in play_frames' output format."""
    import engine_c

    e = engine_c.Engine(tables)
    out = []
    for line in frames_path.read_text().splitlines():
        line = line.split("#", 1)[0].strip()
        if not line:
            continue
        v = [float(x) for x in line.split()]
        w = e.step(v[2:5], np.array(v[5:25]).reshape(5, 4), np.array(v[25:45]).reshape(5, 4),
                   int(v[1]), frame=int(v[0]))
        words = " ".join(f"{int(a)} {int(b)}" for a, b in w)
        acts = " ".join(str(int(a)) for a in e.last_actions)
        out.append(f"{int(v[0])} {words} | {acts}")
    return out


def main() -> int:
    rows = sample_frames()
    head = ("# counter state ball_seen ball_x ball_y, then ours 5 x (seen x y theta), "
            "theirs 5 x (seen x y theta)\n")
    FRAMES.write_text(head + "".join(" ".join(fmt(v) for v in r) + "\n" for r in rows))
    EXPECTED.write_text("\n".join(expected_lines(FRAMES)) + "\n")
    print(f"wrote {FRAMES} and {EXPECTED}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
