"""Conservative pair styles, one file each (evaluator kernel + PairForce subclass)."""
