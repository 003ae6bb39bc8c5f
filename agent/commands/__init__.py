"""The CLI's subcommands (agent/cli.py registers them), and what their printed lines share."""


def plural(n: int, word: str) -> str:
    """"1 tour", "5 tours": a count and its noun, for the lines the commands print."""
    return f"{n} {word}{'' if n == 1 else 's'}"
