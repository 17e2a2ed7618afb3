"""PMKE, the paper's method: the update loop (``planner``), the window's NLP of eq. (4) (``window``) and its
solver (``windowsolve``), the prediction spline (``spline``) and its cost (``splinecost``)."""
