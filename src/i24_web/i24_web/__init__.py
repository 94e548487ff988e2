"""Live views of the running graph in a browser (i24-web)."""
