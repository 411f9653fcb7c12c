"""Planners that read the whole map and plan a tour of it first: an LKH tile tour (``tour.py``
over ``tsp.py``), and the lane tour priced on cleaning time (``lane_tour.py`` over ``lanes.py``
and ``turn_opt.py``)."""
