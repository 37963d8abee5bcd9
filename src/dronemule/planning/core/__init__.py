"""The geometry core of planning: the problem, disks and segments, the coverage predicate,
the spatial queries, results and stopping criteria."""
