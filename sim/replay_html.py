"""A self-contained HTML replay of a recorded match: one file, inline JS and canvas.

The frames travel as compact JSON inside the page (`Recording.compact`);
the page offers play/pause, a scrub slider and a speed choice, and draws the
field to scale with the robots (team colour, heading face, index), the ball,
the score, the clock, the referee situation and, when the recording has
them, each robot's action label. `#f=N` in the address opens it at frame N.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import TYPE_CHECKING, Any

from engine_c import field
from sim.render import BALL_COLOUR, FIELD_COLOUR, TEAM_COLOURS

if TYPE_CHECKING:
    from sim.match import Recording

ACTION_NAMES = ["", "shoot", "dribble", "pass", "intercept", "clear", "mark"]


def field_geometry() -> dict[str, Any]:
    """The field constants the page draws with (all from engine_c.field)."""
    return {
        "half_length": field.HALF_LENGTH,
        "half_width": field.HALF_WIDTH,
        "corner": field.CORNER_TRIANGLE,
        "goal_half_width": field.GOAL_HALF_WIDTH,
        "goal_depth": field.GOAL_DEPTH,
        "goal_area": [field.GOAL_AREA_DEPTH, field.GOAL_AREA_WIDTH],
        "penalty_area": [field.PENALTY_AREA_DEPTH, field.PENALTY_AREA_WIDTH],
        "centre_radius": field.CENTRE_CIRCLE_RADIUS,
        "free_ball_marks": [list(mark) for mark in field.FREE_BALL_MARKS],
        "penalty_mark": field.HALF_LENGTH - field.PENALTY_MARK_DISTANCE,
        "robot_half": field.ROBOT_HALF,
        "ball_radius": field.BALL_RADIUS,
    }


def replay_html(recording: Recording, title: str = "", stride: int = 1) -> str:
    """The page as a string; `stride` keeps every n-th frame (a full match is 36,000)."""
    if len(recording) == 0:
        raise ValueError("the recording has no frames; play at least one frame")
    data = recording.compact(stride)
    data["field"] = field_geometry()
    data["actions_present"] = any(any(frame[5]) for frame in data["frames"])
    data["action_names"] = ACTION_NAMES
    data["colours"] = {"teams": list(TEAM_COLOURS), "ball": BALL_COLOUR, "field": FIELD_COLOUR}
    payload = json.dumps(data, separators=(",", ":")).replace("</", "<\\/")
    heading = title or f"{recording.home} vs {recording.away}"
    return PAGE.replace("@@TITLE@@", _escape(heading)).replace("@@DATA@@", payload)


def write_replay(recording: Recording, path: str | Path, title: str = "", stride: int = 1) -> Path:
    out = Path(path)
    out.write_text(replay_html(recording, title, stride), encoding="utf-8")
    return out


def _escape(text: str) -> str:
    return text.replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;")


PAGE = """<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>@@TITLE@@</title>
<style>
body{font-family:system-ui,sans-serif;background:#111;color:#eee;margin:12px}
#bar{display:flex;gap:10px;align-items:center;margin:6px 0}
#scrub{flex:1}
#score{font-size:20px;font-weight:bold}
.t0{color:@@T0@@}.t1{color:@@T1@@}
canvas{background:#202020;max-width:100%;height:auto}
button,select{font-size:14px}
</style></head><body>
<h3>@@TITLE@@</h3>
<div id="bar"><span id="score"></span><span id="clock"></span><span id="situation"></span></div>
<canvas id="view" width="1000" height="780"></canvas>
<div id="bar2" style="display:flex;gap:10px;align-items:center">
<button id="play">Play</button>
<input id="scrub" type="range" min="0" value="0" step="1">
<label>speed <select id="speed">
<option value="0.25">0.25x</option><option value="0.5">0.5x</option>
<option value="1" selected>1x</option><option value="2">2x</option><option value="4">4x</option>
</select></label><span id="frameno"></span></div>
<script type="application/json" id="match-data">@@DATA@@</script>
<script>
"use strict";
const D = JSON.parse(document.getElementById("match-data").textContent);
const F = D.field, C = D.colours;
const cv = document.getElementById("view"), g = cv.getContext("2d");
const scrub = document.getElementById("scrub"), playBtn = document.getElementById("play");
const speedSel = document.getElementById("speed");
scrub.max = D.frames.length - 1;
const margin = F.goal_depth + 60;
const scale = Math.min(cv.width / (2 * (F.half_length + margin)),
                       cv.height / (2 * F.half_width + 120));
function X(x) { return cv.width / 2 + x * scale; }
function Y(y) { return cv.height / 2 - y * scale; }
function line(pts, close) {
  g.beginPath(); g.moveTo(X(pts[0][0]), Y(pts[0][1]));
  for (const p of pts.slice(1)) g.lineTo(X(p[0]), Y(p[1]));
  if (close) g.closePath();
}
function drawField() {
  const hx = F.half_length, hy = F.half_width, c = F.corner, gw = F.goal_half_width;
  const d = F.goal_depth;
  g.fillStyle = "#202020"; g.fillRect(0, 0, cv.width, cv.height);
  line([[-hx + c, -hy], [hx - c, -hy], [hx, -hy + c], [hx, -gw], [hx + d, -gw], [hx + d, gw],
        [hx, gw], [hx, hy - c], [hx - c, hy], [-hx + c, hy], [-hx, hy - c], [-hx, gw],
        [-hx - d, gw], [-hx - d, -gw], [-hx, -gw], [-hx, -hy + c]], true);
  g.fillStyle = C.field; g.fill(); g.strokeStyle = "white"; g.lineWidth = 2; g.stroke();
  g.lineWidth = 1;
  for (const s of [-1, 1]) {
    for (const a of [F.goal_area, F.penalty_area]) {
      line([[s * hx, -a[1] / 2], [s * (hx - a[0]), -a[1] / 2], [s * (hx - a[0]), a[1] / 2],
            [s * hx, a[1] / 2]], false);
      g.stroke();
    }
    g.setLineDash([3, 3]); line([[s * hx, -gw], [s * hx, gw]], false); g.stroke();
    g.setLineDash([]);
    mark(s * F.penalty_mark, 0);
  }
  line([[0, -hy], [0, hy]], false); g.stroke();
  g.beginPath(); g.arc(X(0), Y(0), F.centre_radius * scale, 0, 2 * Math.PI); g.stroke();
  for (const m of F.free_ball_marks) mark(m[0], m[1]);
}
function mark(x, y) {
  const k = 8;
  g.beginPath(); g.moveTo(X(x) - k / 2, Y(y)); g.lineTo(X(x) + k / 2, Y(y));
  g.moveTo(X(x), Y(y) - k / 2); g.lineTo(X(x), Y(y) + k / 2); g.stroke();
}
function drawRobot(team, i, x, y, th, action) {
  const h = F.robot_half, c = Math.cos(th), s = Math.sin(th);
  const loc = [[h, h], [-h, h], [-h, -h], [h, -h]];
  const pts = loc.map(p => [x + c * p[0] - s * p[1], y + s * p[0] + c * p[1]]);
  line(pts, true); g.fillStyle = C.teams[team]; g.fill();
  g.strokeStyle = "black"; g.lineWidth = 1; g.stroke();
  line([pts[0], pts[3]], false); g.strokeStyle = "white"; g.lineWidth = 3; g.stroke();
  g.lineWidth = 1;
  g.fillStyle = "black"; g.font = "bold 12px sans-serif"; g.textAlign = "center";
  g.textBaseline = "middle"; g.fillText(String(i), X(x), Y(y));
  if (D.actions_present && action > 0) {
    g.fillStyle = "white"; g.font = "11px sans-serif";
    g.fillText(D.action_names[action] || String(action), X(x), Y(y + h) - 9);
  }
}
function span(cls, text) {
  const e = document.createElement("span"); e.className = cls; e.textContent = text; return e;
}
function draw(k) {
  const f = D.frames[k];
  const [t, half, score, ball, robots, actions, situation] = f;
  drawField();
  for (let team = 0; team < 2; team++) {
    for (let i = 0; i < 5; i++) {
      const r = robots[team];
      drawRobot(team, i, r[3 * i], r[3 * i + 1], r[3 * i + 2] / D.angle_scale,
                actions[team * 5 + i]);
    }
  }
  g.beginPath(); g.arc(X(ball[0]), Y(ball[1]), Math.max(F.ball_radius * scale, 3), 0,
                       2 * Math.PI);
  g.fillStyle = C.ball; g.fill(); g.strokeStyle = "black"; g.stroke();
  const board = document.getElementById("score");
  board.replaceChildren(span("t0", D.home + " " + score[0]), " : ",
                        span("t1", score[1] + " " + D.away));
  const mm = Math.floor(t / 60), ss = (t - 60 * mm).toFixed(1).padStart(4, "0");
  document.getElementById("clock").textContent = "half " + (half + 1) + "  " + mm + ":" + ss;
  document.getElementById("situation").textContent = situation;
  document.getElementById("frameno").textContent = (k + 1) + " / " + D.frames.length;
}
let playing = false, pos = 0, last = null;
function tick(now) {
  if (!playing) { last = null; return; }
  if (last !== null) {
    pos += (now - last) / 1000 * D.fps * parseFloat(speedSel.value);
    if (pos >= D.frames.length - 1) { pos = D.frames.length - 1; setPlaying(false); }
  }
  last = now;
  scrub.value = Math.floor(pos); draw(Math.floor(pos));
  if (playing) requestAnimationFrame(tick);
}
function setPlaying(p) {
  playing = p; playBtn.textContent = p ? "Pause" : "Play";
  if (p) { if (pos >= D.frames.length - 1) pos = 0; requestAnimationFrame(tick); }
}
playBtn.onclick = () => setPlaying(!playing);
scrub.oninput = () => { pos = parseInt(scrub.value, 10); draw(pos); };
document.addEventListener("keydown", e => { if (e.key === " ") { e.preventDefault();
  setPlaying(!playing); } });
// "#f=N" in the address opens the replay at frame N (to share a moment)
const start = /#f=([0-9]+)/.exec(location.hash);
pos = start ? Math.min(parseInt(start[1], 10), D.frames.length - 1) : 0;
scrub.value = pos; draw(pos);
</script></body></html>
""".replace("@@T0@@", TEAM_COLOURS[0]).replace("@@T1@@", TEAM_COLOURS[1])
