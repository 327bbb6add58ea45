"""The foot patterns a retarget can give a body (a module of its own, so that the CLI can offer
them without loading the retarget and scipy under it)."""

PATTERNS = ("plantigrade", "digitigrade", "unguligrade")
