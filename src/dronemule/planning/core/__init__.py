"""The geometry core of planning: the problem, disks and segments, the coverage predicate, results and stopping criteria."""
