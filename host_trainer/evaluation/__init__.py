"""Judging what was learned: evaluation matches, Table 1, figures and reports.

evaluate (`mirosot eval`: the C engine as on site against the opponents), match_pool
(those matches in mixed batches over processes), attempts (Table 1's success rates),
float_policy and quantize_report (the float decision rule and how often the fixed-point
engine agrees), scenarios (`mirosot bench skills`), plots (Fig. 7-11), report and
report_html (`mirosot report`) and ablate (`mirosot bench ablations`). Imports
host_trainer.method and host_trainer.training.
"""
