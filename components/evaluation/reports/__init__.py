"""What an evaluation reports: a room's ``results.json`` and table (``report.py``), a suite's rows
and aggregates (``suite_report.py``, ``aggregate.py``, ``suite_figure.py``) and the paper's
Table I beside ours (``table_i.py``)."""
