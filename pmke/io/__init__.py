"""Layer 6, a result on disk and out of it: folders written whole or not at all (``staging``), the result
folder (``result``), text summaries (``report``) and trajectories for a controller (``export``)."""
