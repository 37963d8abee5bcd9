"""Plotting, kept apart from solving: ``plan`` (the flight over the regions, plan.png) and
``range`` (the energy curves against the range, range.png)."""
