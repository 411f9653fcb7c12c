"""Boustrophedon cellular decomposition: cells from a sweep line (``decomposition.py``), toured
(``cell_tour.py``) and swept lane by lane (``boustrophedon.py``), as ipa_coverage_planning and
most commercial robots do."""
