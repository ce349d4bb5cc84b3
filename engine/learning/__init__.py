"""The learning: tile coding, state features, the learners and the named
agents built from them. Never imports the sensor or the running of sessions."""
