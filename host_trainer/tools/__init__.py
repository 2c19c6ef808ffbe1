"""What is built from a run, around the method: the commands that read a run directory.

export (`mirosot export`: a run's checkpoint as tables, full / compact / vote / safe, C
source; `float_policy` of a run), report and report_html (`mirosot report`: the run beside
its references, Table 1, Fig. 7-11, quantisation, replay), ablate (`mirosot bench
ablations`) and default_team (`mirosot default-team`: the shipped team from committed
probe configs). Imports method, evaluation and training; no other group of host_trainer
imports tools (host_trainer.cli registers their verbs).
"""
