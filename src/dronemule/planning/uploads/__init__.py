"""Upload-aware planning: the collection schedule (windows, holds), its independent check and
the upload-aware search."""
