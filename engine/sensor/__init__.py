"""The sensor: the camera thread, the MediaPipe tracker, the model bundle,
and the face sources the app reads (camera → tracker → 68 points)."""
