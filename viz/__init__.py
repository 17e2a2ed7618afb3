"""Browser replay (meshcat) and the paper's figures (matplotlib) for pmke results."""
