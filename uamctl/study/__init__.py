"""The source papers' experiments reproduced on uamctl's plant (``uamctl study``)."""
