"""The HTML page of `mirosot report` (host_trainer/tools/report.py): one self-contained file.

No script, no network: the page links only files of its own report directory (the
figures, the replay's poster and the replay page). Sections, in order (the `id`s are
stable, tests/test_trainer_report.py checks them):

- `result`: the team's goal difference per match against each opponent beside the two
  references played on the same seeds (the untrained start of the run's config, the
  shipped default team), each with its 95 % interval, and whether it beats tier1;
- `table1`: the paper's Table 1 columns for this run, each opponent's row beside the
  paper's row for its opponent, then the match columns;
- `curves`: Fig. 7-11, each with its caption and the numbers behind it;
- `quantisation`: float vs fixed-point decision agreement;
- `replay`: a poster frame, one click from the HTML replay;
- `run`: the run's config (TOML) and the commands that trained it and made this report.

Readable at a phone's width: wide tables scroll inside their box, figures shrink.
"""

from __future__ import annotations

import html
import math
from typing import Any

from host_trainer.evaluation.evaluate import PAPER_TABLE1
from host_trainer.evaluation.plots import FIGURES, from_games, plotted_key

REFERENCES = {"untrained": "the untrained start (this config at trial 0)",
              "default": "the shipped default team (--tables default)"}

CSS = """
:root{--fg:#1d232a;--muted:#5b6570;--line:#d5dbe1;--band:#f3f6f8;--ours:#0b5cad;
--good:#1a7f37;--bad:#b42318}
*{box-sizing:border-box}
body{font-family:system-ui,-apple-system,"Segoe UI",Roboto,sans-serif;color:var(--fg);
margin:0;line-height:1.45;background:#fff}
main{max-width:64rem;margin:0 auto;padding:1rem}
h1{font-size:1.55rem;margin:.4rem 0 .3rem}
h2{font-size:1.2rem;margin:2rem 0 .5rem;padding-bottom:.2rem;border-bottom:2px solid var(--line)}
h3{font-size:1rem;margin:1.2rem 0 .3rem}
p,li{max-width:48rem}
.muted{color:var(--muted);font-size:.9rem}
nav{font-size:.9rem;margin:.3rem 0 1rem;display:flex;flex-wrap:wrap;gap:.2rem .9rem}
nav a{white-space:nowrap}
.verdict{border-left:6px solid var(--muted);background:var(--band);padding:.6rem .9rem;
margin:.8rem 0;font-size:1.05rem}
.verdict.yes{border-color:var(--good)}
.verdict.no{border-color:var(--bad)}
.scroll{overflow-x:auto;-webkit-overflow-scrolling:touch;margin:.4rem 0}
table{border-collapse:collapse;font-size:.9rem;font-variant-numeric:tabular-nums}
th,td{border:1px solid var(--line);padding:.28rem .5rem;text-align:right;white-space:nowrap}
th{background:var(--band);font-weight:600;white-space:normal;vertical-align:bottom}
td.name,th.name{text-align:left}
tr.paper td{color:var(--muted);background:#fafbfc}
tr.ours td.name{color:var(--ours);font-weight:600}
tr.group td{border-top:2px solid #9aa5b1}
td.pos{color:var(--good)}
td.neg{color:var(--bad)}
figure{margin:1.4rem 0;padding:0;display:flex;flex-wrap:wrap;gap:.4rem 1.2rem;
align-items:flex-start}
figure img{flex:0 1 640px;max-width:100%;height:auto;border:1px solid var(--line)}
figure .scroll{flex:0 1 auto;max-width:100%}
figcaption{font-size:.9rem;margin:.3rem 0;flex:1 1 100%;order:2}
figure .scroll{order:1}
pre{background:var(--band);padding:.6rem;overflow-x:auto;font-size:.82rem;
white-space:pre-wrap;word-break:break-word}
code{font-size:.88em;overflow-wrap:anywhere}
pre#config{columns:2 18rem;column-gap:2rem}
.poster img{max-width:100%;height:auto;border:1px solid var(--line)}
@media (max-width:600px){main{padding:.6rem}h1{font-size:1.25rem}
th,td{padding:.2rem .3rem;font-size:.78rem}td.name{white-space:normal;min-width:5.5rem}}
"""

SECTIONS = (("result", "Result against the references"), ("table1", "Table 1"),
            ("curves", "Learning curves (Fig. 7-11)"), ("quantisation", "Quantisation"),
            ("replay", "Replay"), ("run", "The run"))
CAPTIONS = {
    "fig7_prediction_accuracy.png": "Share of decisions at which the PNN's most probable "
    "action for a field player was the action it then took (Eq 4-10), in the training "
    "trials of each evaluation period.",
    "fig8_score_difference.png": "Goals for minus goals against per training match of "
    "each evaluation period (the exploring team, against the curriculum's tier).",
    "fig9_possession.png": "Our share of the frames in which either team held the ball.",
    "fig10_ball_in_opponent_half.png": "Share of the frames with the ball in the half we "
    "attack.",
    "fig11_success_rates.png": "Success rates of the skill episodes of clear, intercept, "
    "shoot and pass in training (host_trainer/method/success.py; the match statistic of Table 1 "
    "counts attempts instead).",
}


def esc(value: Any) -> str:
    return html.escape(str(value), quote=True)


def pct(v: float | None, digits: int = 1) -> str:
    return "-" if v is None or (isinstance(v, float) and math.isnan(v)) \
        else f"{100.0 * v:.{digits}f}"


def _signed(v: float) -> str:
    return "pos" if v > 0 else "neg" if v < 0 else ""


def _gd_cell(m: dict[str, Any] | None) -> str:
    if m is None:
        return "<td>-</td>"
    gd = m["goal_diff_per_match"]
    ci = m.get("goal_diff_ci95")
    interval = (f'<br><span class="muted">[{ci[0]:+.2f}, {ci[1]:+.2f}]</span>'
                if ci is not None else "")
    return (f'<td class="{_signed(gd)}">{gd:+.2f}{interval}<br><span class="muted">'
            f'{m["goals_for"]}:{m["goals_against"]}, wins {pct(m["win_rate"], 0)} %</span></td>')


def verdict(result: dict[str, Any], opponent: str = "tier1") -> tuple[str, str]:
    """(css class, sentence): does the team beat `opponent` at 95 % confidence?"""
    m = result["opponents"].get(opponent)
    if m is None:
        return "", f"{opponent} was not played."
    ci = m.get("goal_diff_ci95")
    n, secs = result["matches"], result["seconds"]
    what = (f"{m['goals_for']}:{m['goals_against']} over {n} matches of {secs:g} s, "
            f"goal difference per match {m['goal_diff_per_match']:+.2f}")
    if ci is None:
        return "", f"Against {opponent}: {what} (one match: no interval)."
    interval = f"95 % interval [{ci[0]:+.2f}, {ci[1]:+.2f}]"
    if ci[0] > 0:
        return "yes", f"The team beats {opponent}: {what}, {interval} (above 0)."
    if ci[1] < 0:
        return "no", f"The team loses to {opponent}: {what}, {interval} (below 0)."
    return "no", (f"Not resolved against {opponent}: {what}, {interval} holds 0 "
                  "(more matches would tell).")


def result_section(result: dict[str, Any], references: dict[str, Any],
                   labels: dict[str, str]) -> list[str]:
    cls, sentence = verdict(result)
    out = [f'<p class="verdict {cls}">{esc(sentence)}</p>']
    refs = [k for k in labels if k in references] + [k for k in references if k not in labels]
    head = "".join(f"<th>{esc(labels.get(r, r))}</th>" for r in refs)
    out.append('<div class="scroll"><table id="comparison"><thead><tr><th class="name">'
               f"Opponent</th><th>this run</th>{head}</tr></thead><tbody>")
    for name, m in result["opponents"].items():
        cells = "".join(_gd_cell(references[r]["opponents"].get(name)) for r in refs)
        out.append(f'<tr><td class="name">{esc(name)}</td>{_gd_cell(m)}{cells}</tr>')
    out.append("</tbody></table></div>")
    out.append(f'<p class="muted">Goal difference per match (goals for minus against), the '
               f"95 % interval of its mean (Student's t over the matches), goals and win rate; "
               f"every column on the same seeds ({result['matches']} matches per opponent, "
               f"{result['seconds']:g} s each, seed {result['seed']}, the C engine as on "
               f"site). '-' = not played.</p>")
    return out


def table1_section(result: dict[str, Any], paper: dict[str, tuple[float, ...]]) -> list[str]:
    cols = ("Prediction", "Clearance", "Intercept", "Shoot", "Pass")
    out = ['<div class="scroll"><table id="table1-paper"><thead><tr><th class="name">'
           "Team vs opponent</th>" + "".join(f"<th>{c} %</th>" for c in cols)
           + "</tr></thead><tbody>"]
    for (name, m), (pname, prow) in zip(result["opponents"].items(), paper.items(),
                                        strict=False):
        s, att = m["success"], m["attempts"]
        ours = [pct(m["prediction_accuracy"])] + [
            f'{pct(s[k])}<br><span class="muted">of {att[k]}</span>'
            for k in ("clear", "intercept", "shoot", "pass")]
        out.append(f'<tr class="ours group"><td class="name">this run vs {esc(name)}</td>'
                   + "".join(f"<td>{c}</td>" for c in ours) + "</tr>")
        out.append(f'<tr class="paper"><td class="name">paper vs {esc(pname)}</td>'
                   + "".join(f"<td>{v:.1f}</td>" for v in prow) + "</tr>")
    out.append("</tbody></table></div>")
    out.append('<p class="muted">Ours: success = completions / attempts in the evaluation '
               "matches (host_trainer/evaluation/attempts.py; \"of N\" = attempts), "
               "prediction = the engine's PNN prediction against the action taken; tier1..tier4 "
               "stand in for the paper's opponents 1..4, whose strength the paper does not give. "
               "Paper: "
               "real robots in tournament games (its Table 1).</p>")
    out.append('<h3>Match statistics</h3><div class="scroll"><table id="table1-matches">'
               '<thead><tr><th class="name">Opponent</th><th>Goals</th><th>Goal diff / '
               "match</th><th>Win %</th><th>Possession %</th><th>Ball in opp. half %</th>"
               "</tr></thead><tbody>")
    for name, m in result["opponents"].items():
        gd = m["goal_diff_per_match"]
        out.append(f'<tr><td class="name">{esc(name)}</td>'
                   f"<td>{m['goals_for']}:{m['goals_against']}</td>"
                   f'<td class="{_signed(gd)}">{gd:+.2f}</td><td>{pct(m["win_rate"])}</td>'
                   f"<td>{pct(m['possession'])}</td><td>{pct(m['ball_in_opponent_half'])}</td>"
                   "</tr>")
    out.append("</tbody></table></div>")
    return out


def _value(row: dict[str, Any], key: str) -> float | None:
    v = row.get(key)
    if v is None or isinstance(v, str):
        return None
    v = float(v)
    return None if math.isnan(v) else v


def figure_numbers(rows: list[dict[str, Any]], keys: list[str], share: bool) -> str:
    """The figure's points as a table: trial, tier, one column per curve."""
    unit = " %" if share else ""
    head = "".join(f"<th>{esc(k.removeprefix('eval_').removeprefix('success_'))}{unit}</th>"
                   for k in keys)
    body = []
    for r in rows:
        vals = [_value(r, k) for k in keys]
        cells = "".join(f"<td>{'-' if v is None else pct(v) if share else f'{v:+.2f}'}</td>"
                        for v in vals)
        body.append(f"<tr><td>{esc(r.get('trial', ''))}</td>"
                    f'<td class="name">{esc(r.get("tier", ""))}</td>{cells}</tr>')
    return ('<div class="scroll"><table class="numbers"><thead><tr><th>trial</th>'
            f'<th class="name">tier</th>{head}</tr></thead><tbody>' + "".join(body)
            + "</tbody></table></div>")


def _trend(rows: list[dict[str, Any]], key: str, share: bool) -> str:
    vals = [v for v in (_value(r, key) for r in rows) if v is not None]
    if not vals:
        return "no value yet"
    show = (lambda v: f"{pct(v)} %") if share else (lambda v: f"{v:+.2f}")
    return f"first period {show(vals[0])}, last {show(vals[-1])}, best {show(max(vals))}"


def curves_section(rows: list[dict[str, Any]], figures: list[str]) -> list[str]:
    matches = sorted({int(r.get("matches", 0) or 0) for r in rows})
    source = (f"the evaluation games at its end ({rows[-1]['eval_games']} games of "
              f"{rows[-1]['eval_game_seconds']:g} s against the period's opponent, the C "
              "engine on the tables of that moment, as the paper's Sect. 4)"
              if from_games(rows) else "its training play")
    out = [f'<p class="muted">One point per evaluation period of training ({len(rows)} '
           f"periods; training matches per period: {', '.join(map(str, matches))}), from "
           f"{source}, in the run's metrics.json; the x axis is the trial count at the end "
           "of the period, dotted lines mark a curriculum step.</p>"]
    for name in figures:
        title, plain, ylabel = FIGURES[name]
        keys = [plotted_key(rows, k) for k in plain]  # the evaluation games' when played
        share = ylabel.startswith("share")
        trend = "; ".join(f"{k.removeprefix('eval_').removeprefix('success_')}: "
                          f"{_trend(rows, k, share)}"
                          for k in keys) if len(keys) > 1 else _trend(rows, keys[0], share)
        out.append(f'<figure id="{esc(name.split("_")[0])}"><img src="{esc(name)}" '
                   f'alt="{esc(title)}" width="640" height="400" loading="lazy">'
                   f"<figcaption><strong>{esc(title)}.</strong> {esc(CAPTIONS[name])} "
                   f"{esc(trend)}.</figcaption>{figure_numbers(rows, keys, share)}</figure>")
    return out


def quantisation_section(quant: dict[str, Any]) -> list[str]:
    def rate(key: str) -> str:
        v = quant.get(key)
        return "-" if v is None else f"{100.0 * v:.2f} %"

    met = "met" if quant.get("met") else "NOT met"
    return [f"<p>Over {quant.get('decisions', 0)} decisions of field players in the "
            f"evaluation matches, the fixed-point C engine and the float policy of the "
            f"checkpoint (on the engine's own state variables) chose the same action in "
            f"<strong>{rate('agreement')}</strong> ({quant.get('agree', 0)} of "
            f"{quant.get('decisions', 0)}; aim {100 * quant.get('aim', 0.99):.0f} %: {met}). "
            f"Given the engine's PNN posteriors: {rate('agreement_given_posteriors')}; "
            f"PNN predictions agree in {rate('prediction_agreement')}.</p>"]


def replay_section(replay: str | None, poster: str | None) -> list[str]:
    if replay is None:
        return ["<p>No frames were recorded.</p>"]
    img = (f'<img src="{esc(poster)}" alt="a frame of the replay: click to open it" '
           'width="576" height="444">' if poster else esc(replay))
    return [f'<p class="poster"><a href="{esc(replay)}">{img}</a></p>',
            f'<p>Match 0 against tier1 as the C engine played it: <a href="{esc(replay)}">'
            f"open the replay</a> (one page, play / pause, scrub, speed; the robots' actions "
            "are labelled).</p>"]


def config_toml(config: dict[str, Any]) -> str:
    def value(v: Any) -> str:
        if isinstance(v, bool):
            return "true" if v else "false"
        if isinstance(v, str):
            return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
        if isinstance(v, list):
            return "[" + ", ".join(value(x) for x in v) + "]"
        return repr(v)

    return "\n".join(f"{k} = {value(v)}" for k, v in config.items())


def run_section(run: Any, train_log: list[dict[str, Any]], command: str) -> list[str]:
    out = []
    if train_log:
        first = train_log[0]
        minutes = sum(float(e.get("seconds", 0.0)) for e in train_log) / 60.0
        out.append(f"<p>Trained by <code>{esc(first.get('command', ''))}</code> "
                   f"({len(train_log)} invocation{'s' if len(train_log) != 1 else ''}, "
                   f"{minutes:.1f} min of wall clock in total, started "
                   f"{esc(first.get('started', '?'))}).</p>")
    else:
        out.append("<p>The run holds no record of its training command (trained before "
                   "train_command.json existed, or not by <code>mirosot train</code>).</p>")
    if command:
        out.append(f"<p>This report: <code>{esc(command)}</code></p>")
    out.append("<h3>Config</h3><p class=\"muted\">The run's TrainConfig (config.json) as "
               "TOML; every field is documented in host_trainer/method/config.py.</p>")
    out.append(f"<pre id=\"config\">{esc(config_toml(run.config.to_dict()))}</pre>")
    return out


def report_page(*, run_name: str, run: Any, summary: dict[str, Any], result: dict[str, Any],
                references: dict[str, Any], quant: dict[str, Any], rows: list[dict[str, Any]],
                figures: list[str], replay: str | None, poster: str | None,
                train_log: list[dict[str, Any]], command: str) -> str:
    """The whole page (module docstring) as a string."""
    labels = {"untrained": "untrained start", "default": "shipped default"}
    body = [f"<h1>Run <code>{esc(run_name)}</code></h1>",
            f'<p class="muted">{run.trial} of {run.config.trials} trials trained; '
            f"{summary['learned_rules']} of 729 rules learned; tables {summary['bytes']} bytes, "
            f"sha256 <code>{esc(result['tables_sha256'][:16])}</code>...; "
            f"selection {esc(run.config.selection)}, {run.config.n_joint_teammates} "
            "teammates in the joint action.</p>",
            "<nav>" + "".join(f'<a href="#{k}">{esc(v)}</a>' for k, v in SECTIONS) + "</nav>"]
    parts = {"result": result_section(result, references, labels)
             + ['<p class="muted">References: ' + "; ".join(
                 f"<em>{esc(labels[k])}</em> = {esc(v)}" for k, v in REFERENCES.items()
                 if k in references) + ".</p>"] * bool(references),
             "table1": table1_section(result, PAPER_TABLE1),
             "curves": curves_section(rows, figures),
             "quantisation": quantisation_section(quant),
             "replay": replay_section(replay, poster),
             "run": run_section(run, train_log, command)}
    for key, title in SECTIONS:
        body.append(f'<section id="{key}"><h2>{esc(title)}</h2>')
        body += parts[key]
        body.append("</section>")
    return ("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">\n"
            '<meta name="viewport" content="width=device-width, initial-scale=1">\n'
            f"<title>MiroSot run report: {esc(run_name)}</title>\n<style>{CSS}</style>\n"
            "</head><body><main>\n" + "\n".join(body) + "\n</main></body></html>\n")
