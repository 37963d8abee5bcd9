"""Single-flight solvers: the order of visit (TSP backends), the collection points (the
paper's K candidates, exact points) and ``solve``."""
