"""The CLI's subcommands (agent/cli.py registers them), and what their printed lines share."""


def context_label(kind: str, text: str) -> str:
    """A context as the robot's dialogue writes it ("Dining Room" -> "dining_room"); control and
    invisible characters and overlong names are refused, not silently dropped, and so is
    "unknown" (perception.looking.UNKNOWN: what the robot calls a place it does not know; found
    in review, `kb rename kitchen unknown` broke every later session)."""
    from dialogue.labels import normalise_label
    from knowledge.names import check_name
    from normbot.errors import DialogueError, KnowledgeBaseError

    from perception.looking import UNKNOWN

    check_name(kind, text)
    try:
        label = normalise_label(text)
    except DialogueError:
        what = "is no name" if any(c.isalnum() for c in text) else "has no letters or digits"  # "the", "!!!"
        raise KnowledgeBaseError(f"{kind} {text!r} {what}; give a name like 'kitchen'") from None
    if label == UNKNOWN:  # what the robot calls a place of no learned kind: its answers would never be used
        raise KnowledgeBaseError(f"{kind} {text!r} is what the robot calls a place it does not know; "
                                 "give the place's name")
    return label


def plural(n: int, word: str) -> str:
    """"1 tour", "5 tours": a count and its noun, for the lines the commands print."""
    return f"{n} {word}{'' if n == 1 else 's'}"


#: --policy's help, the same wherever a question policy is picked (dialogue/policies.py and
#: dialogue/checks.py say how each one scores a question); argparse fills in the default.
POLICY_HELP = ("which norm question to ask next: uncertainty (the one whose answer is expected to put the most "
               "decisions right), random (the paper's: permission questions about random actions), check "
               "(uncertainty, plus a few repeated questions while a person is new, to find a careless one early); "
               "default %(default)s")

#: --default's help: what the reasoner (agent/reasoner.py, rule 5) does with an unsettled norm.
DEFAULT_HELP = ("what the robot does with an action whose norm is not settled (never learned, or the answers "
                "disagree): cautious does not do it (staying quiet is always allowed), permissive does; "
                "default %(default)s")
