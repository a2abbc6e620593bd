"""Errors of the core that a user can cause and fix."""


class ConfigError(ValueError):
    """A configuration file is wrong; the message names the file and the key."""

    def __init__(self, source, key, message):
        self.source = str(source)
        self.key = key
        self.message = message
        where = f'{self.source}: {key}' if key else self.source
        super().__init__(f'{where}: {message}')
