"""Missions: from a deployment on the ground to a flight plan ground-control software loads.

``projection`` (WGS84 <-> local metric CRS, geodesic checks), ``deployment`` (a sensors file
read into a :class:`~dronemule.planning.core.problem.Problem` with its projection) and ``export``
(QGroundControl ``.plan``, MAVLink ``QGC WPL 110``, KML, GeoJSON, CSV).
"""
