"""Errors the engine raises about its inputs."""


class ConfigError(ValueError):
    """A bad setting. ``field`` is the setting's name as the config spells it
    (``users``, ``max_steps``, ``set``), so a front end can name its own
    option for it; ``detail`` says what is wrong with it."""

    def __init__(self, field: str, detail: str) -> None:
        super().__init__(f"{field}{'' if detail.startswith(':') else ' '}{detail}")
        self.field = field
        self.detail = detail
