"""``emberline evaluate``: the paper's Evaluation Design carried out end to end, with a report
that gives each abstract claim a verdict computed from the numbers.

Modules, one concern each: ``plan`` (the grid of cells per size, stable keys), ``cells`` (the
cell functions: a mission, a perception sequence, an RDP sweep), ``mission_metrics`` (IoU over
time, heading jitter, signed-distance statistics), ``corners`` (corner Hausdorff, message
bytes, the knee), ``power`` (the quadrotor power model and its sourced parameters),
``embedded`` (the SoC scaling factor), ``tables`` and ``sections`` (mean ± CI tables as CSV),
``claims`` (verdicts), ``plots``, ``report`` / ``report_md`` / ``report_html`` (the report),
``store`` (one JSON per finished cell, resume), ``run`` (the orchestration through
``trials.executor``) and ``cli``.
"""
