"""Benchmarks (``facevalue bench``): each returns a JSON-ready dict."""
