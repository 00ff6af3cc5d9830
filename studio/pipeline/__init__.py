"""``studio process``: one sequence end to end (hull baseline, CNN shadows, scores, Cycles renders)."""
