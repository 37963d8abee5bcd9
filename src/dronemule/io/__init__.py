"""Input and output files: the sensor readers (``sensors_csv``: metric or lat/lon CSV,
``geojson_reader``: GeoJSON Points, ``cetsp``: Mennell's benchmark format), each failing with
an :class:`~dronemule.errors.InputError` naming file, row and field, and ``atomic``: every
output written to a temporary file, synced and renamed, so no partial file is ever left."""
