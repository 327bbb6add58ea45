"""The command table, each command built when it is first asked for.

typer builds the click command of every registered function (its options read from the
signature) before it runs any: with thirteen commands that is most of the CLI's start-up, and
the modules of all of them imported. `LazyCommands` is the group's ``commands`` mapping with
the names of all and the click commands of those asked for: running ``mkmquad info`` builds
``info`` alone; ``mkmquad --help``, a shell completion and a typo's suggestion see every name.
Each is built by typer itself (``get_command_from_info``), as a `coerce.PlainCommand` (the
CLI's value conversion without pydantic).
"""

from __future__ import annotations

import importlib
from collections.abc import Callable, Iterator, MutableMapping


def build_command(callback: Callable):
    """The click command typer builds for ``callback`` (as ``app.command()(callback)``)."""
    from typer.main import get_command_from_info
    from typer.models import CommandInfo

    from .coerce import PlainCommand

    return get_command_from_info(CommandInfo(callback=callback, cls=PlainCommand),
                                 pretty_exceptions_short=True, rich_markup_mode=None)


class LazyCommands(MutableMapping):
    """``name -> click command``: ``built`` as given, the names in ``elsewhere`` (name ->
    module, relative to ``package``; the function is the command's name) built on first
    lookup, each callback passed through ``wrap`` first."""

    def __init__(self, built: MutableMapping, elsewhere: dict[str, str], package: str,
                 wrap: Callable = lambda f: f):
        self._built = dict(built)
        self._elsewhere = {k: v for k, v in elsewhere.items() if k not in self._built}
        self._order = [*self._built, *self._elsewhere]
        self._package, self._wrap = package, wrap

    def __getitem__(self, name: str):
        if name not in self._built:
            module = self._elsewhere[name]  # KeyError: no such command
            callback = getattr(importlib.import_module(module, self._package), name)
            self._built[name] = build_command(self._wrap(callback))
        return self._built[name]

    def __setitem__(self, name: str, command) -> None:
        if name not in self:
            self._order.append(name)
        self._built[name] = command

    def __delitem__(self, name: str) -> None:
        if name not in self:
            raise KeyError(name)
        self._built.pop(name, None)
        self._elsewhere.pop(name, None)
        self._order.remove(name)

    def __iter__(self) -> Iterator[str]:
        return iter(list(self._order))

    def __len__(self) -> int:
        return len(self._order)

    def __contains__(self, name: object) -> bool:
        return name in self._built or name in self._elsewhere
