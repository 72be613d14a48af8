class FaceKeepError(Exception):
    """An expected failure with a message for the artist (no traceback)."""
