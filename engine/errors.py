"""Errors the engine raises about its inputs."""


class ConfigError(ValueError):
    """A bad setting. ``field`` is the setting's name as the config spells it
    (``users``, ``max_steps``, ``set``), so a front end can name its own
    option for it; ``detail`` says what is wrong with it."""

    def __init__(self, field: str, detail: str) -> None:
        self.field = field
        self.detail = detail
        super().__init__(self.naming(field))

    def naming(self, name: str) -> str:
        """The message, with the field called ``name`` (a front end's option)."""
        return f"{name}{'' if self.detail.startswith(':') else ' '}{self.detail}"
