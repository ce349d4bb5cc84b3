"""facevalue's terminal front end (Textual) and command line."""
