"""The app's screens: start, help, quit confirmation, end-of-session summary."""
