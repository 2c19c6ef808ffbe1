"""Judging a team: the C engine's matches as on site, Table 1, the quantisation agreement,
the skill scenarios and the figures.

evaluate (`mirosot eval`: the C engine against the opponents, the paper's Table 1 and the
eval JSON, `PAPER_TABLE1`), match_pool (those matches in mixed batches over processes),
attempts (Table 1's success rates), float_policy and quantize_report (the float decision
rule of a table and how often the fixed-point engine agrees with it), scenarios (`mirosot
bench skills`) and plots (Fig. 7-11 from a run's metrics). Imports host_trainer.method
only: it judges tables, not runs, so the training loop can play the paper's evaluation
games with it.
"""
