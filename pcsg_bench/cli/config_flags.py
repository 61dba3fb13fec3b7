"""Command-line flags from a config dataclass: defaults, types and help live in the dataclass.

:func:`add_config_arguments` adds one flag per field of a config dataclass:

* the name is ``--field-name``; a ``bool`` field is a switch: ``--field-name`` for a False
  default, ``--no-field-name`` (storing False) for a True one;
* the default is the field's, and a field without one is a required flag;
* the type comes from the annotation: ``int``, ``float`` or ``str`` (``X | None`` as ``X``), a
  ``tuple[X, ...]`` as a list of ``X`` (``nargs="+"``);
* the help is the field's entry in the ``Attributes:`` section of the class docstring (Google
  style), with the default appended.

Where the command line differs from what is derived (a flag name, a checked type, choices from a
registry, a repeatable flag) a :class:`Flag` says so; fields with no command-line form (dicts,
settings only the library sets) are excluded by name. :func:`config_from_args` builds the config
back from the parsed namespace.
"""

from __future__ import annotations

import argparse
import dataclasses
import inspect
import re
import types
import typing
from collections.abc import Callable, Collection, Mapping, Sequence
from typing import Any, TypeVar

__all__ = ["Flag", "add_config_arguments", "config_from_args", "field_docs"]

_T = TypeVar("_T")

#: Annotations a flag can parse directly.
_SCALARS = (int, float, str)
#: Unit markers of the docstrings that say nothing on a command line.
_NOISE = re.compile(r"\s*\[(?:-|bool)\]")
#: Sphinx roles (``:class:`X```) and inline literals (````x````) of the docstrings.
_ROLE = re.compile(r":[a-z]+:`~?([^`]+)`")
_LITERAL = re.compile(r"``([^`]+)``")


@dataclasses.dataclass(frozen=True)
class Flag:
    """How one config field appears on the command line, where that differs from the derived.

    Attributes:
        name: Flag name; None = ``--field-name`` (``--no-field-name`` for a True bool).
        type: Converter of the flag's text (e.g. a positive-integer check); None = from the
            field's annotation.
        choices: The allowed values; None = any.
        help: Help text; None = the field's docstring entry.
        nargs: argparse ``nargs`` of a tuple field; None = "+" (one or more).
        action: argparse action, e.g. "append" for a repeatable flag; None = derived.
    """

    name: str | None = None
    type: Callable[[str], Any] | None = None
    choices: Collection[Any] | None = None
    help: str | None = None
    nargs: str | None = None
    action: str | None = None


def field_docs(cls: type) -> dict[str, str]:
    """Field name → its entry in the ``Attributes:`` section of ``cls``'s docstring.

    An entry is ``name: text`` indented one level below ``Attributes:``; deeper-indented lines
    continue it. Lines are joined with single spaces.
    """
    lines = inspect.cleandoc(cls.__doc__ or "").splitlines()
    docs: dict[str, str] = {}
    try:
        start = next(i for i, line in enumerate(lines) if line.strip() == "Attributes:")
    except StopIteration:
        return docs
    indent, name = None, None
    for line in lines[start + 1 :]:
        if not line.strip():
            continue
        depth = len(line) - len(line.lstrip())
        if indent is None:
            indent = depth
        if depth < indent:
            break  # the next section
        if depth == indent:
            name, _, text = line.strip().partition(":")
            docs[name] = text.strip()
        elif name is not None:
            docs[name] += " " + line.strip()
    return docs


def add_config_arguments(
    parser: argparse.ArgumentParser,
    cls: type,
    *,
    flags: Mapping[str, Flag] | None = None,
    exclude: Collection[str] = (),
    one_of: Sequence[Collection[str]] = (),
) -> None:
    """Add a flag for every field of the config dataclass ``cls`` (see the module docstring).

    Args:
        parser: The (sub-)command's parser.
        cls: A dataclass whose docstring documents every field under ``Attributes:``.
        flags: Field name → how it differs on the command line.
        exclude: Fields without a flag (they keep their default).
        one_of: Groups of fields of which exactly one must be given (a required mutually
            exclusive group, placed where its first field is).

    Raises:
        TypeError: A field has no docstring entry, or a type no flag can parse (a dict: exclude
            it).
    """
    flags = flags or {}
    docs = field_docs(cls)
    hints = typing.get_type_hints(cls)
    fields = [f for f in dataclasses.fields(cls) if f.name not in exclude]
    # A field named in another's docs (``out``) is shown as its flag (--out).
    names = {f.name: _flag_name(f, hints[f.name], flags.get(f.name)) for f in fields}
    groups: dict[int, argparse._MutuallyExclusiveGroup] = {}
    for f in fields:
        if f.name not in docs:
            raise TypeError(f"{cls.__name__}.{f.name} has no entry under 'Attributes:'")
        container: Any = parser
        for k, group in enumerate(one_of):
            if f.name in group:
                if k not in groups:
                    groups[k] = parser.add_mutually_exclusive_group(required=True)
                container = groups[k]
        flag = flags.get(f.name, Flag())
        options = _flag_options(cls, f, hints[f.name], flag, names[f.name])
        options["help"] = _help(flag.help or docs[f.name], f, names)
        container.add_argument(names[f.name], dest=f.name, **options)


def config_from_args(cls: type[_T], args: argparse.Namespace | Mapping[str, Any]) -> _T:
    """The config ``cls`` from parsed flags: every field found in ``args``, lists as tuples.

    Keys of ``args`` that are not fields (the parser's own, e.g. the sub-command) are left out,
    and so are values that are ``None``, which leaves the field's default.
    """
    values = vars(args) if isinstance(args, argparse.Namespace) else dict(args)
    kwargs = {
        f.name: tuple(v) if isinstance(v, list) else v
        for f in dataclasses.fields(cls)  # type: ignore[arg-type]
        if (v := values.get(f.name)) is not None
    }
    return cls(**kwargs)


def _flag_name(f: dataclasses.Field, hint: Any, flag: Flag | None) -> str:
    """``--field-name``, ``--no-field-name`` for a True bool, or the :class:`Flag`'s name."""
    if flag is not None and flag.name is not None:
        return flag.name
    dashed = f.name.replace("_", "-")
    return f"--no-{dashed}" if hint is bool and f.default is True else f"--{dashed}"


def _default(f: dataclasses.Field) -> Any:
    """The field's default; ``MISSING`` for a field without one (a required flag)."""
    if f.default_factory is not dataclasses.MISSING:
        return f.default_factory()
    return f.default


def _flag_options(
    cls: type, f: dataclasses.Field, hint: Any, flag: Flag, name: str
) -> dict[str, Any]:
    """The ``add_argument`` keywords of field ``f`` (flag ``name``) but its help."""
    default = _default(f)
    if hint is bool:
        action = flag.action or ("store_false" if default else "store_true")
        return {"action": action, "default": bool(default)}
    scalar, many = _parse_type(cls, f.name, hint)
    options: dict[str, Any] = {"type": flag.type or scalar}
    if default is dataclasses.MISSING:
        options["required"] = True
    else:
        options["default"] = default
    if flag.choices is not None:
        options["choices"] = list(flag.choices)  # shown as {a,b}, which a metavar would hide
    else:
        options["metavar"] = name.lstrip("-").replace("-", "_").upper()
    if flag.action is not None:
        options["action"] = flag.action
    elif many:
        options["nargs"] = flag.nargs or "+"
    return options


def _parse_type(cls: type, name: str, hint: Any) -> tuple[type, bool]:
    """``(type of one value, whether the flag takes a list)`` of an annotation."""
    if typing.get_origin(hint) in (typing.Union, types.UnionType):
        args = [a for a in typing.get_args(hint) if a is not type(None)]
        if len(args) == 1:
            hint = args[0]
    if hint in _SCALARS:
        return hint, False
    args = typing.get_args(hint)
    if typing.get_origin(hint) is tuple and len(args) == 2 and args[1] is Ellipsis:
        if args[0] in _SCALARS:
            return args[0], True
    raise TypeError(f"{cls.__name__}.{name}: no command-line form for {hint!r}; exclude it")


def _help(doc: str, f: dataclasses.Field, names: Mapping[str, str]) -> str:
    """A docstring entry as help: markup and unit markers dropped, fields named by their flags,
    the default appended."""

    def literal(m: re.Match) -> str:
        return names.get(m.group(1), m.group(1))

    text = _LITERAL.sub(literal, _ROLE.sub(r"\1", _NOISE.sub("", doc))).rstrip(".")
    first = text.split(" ", 1)[0]
    if first[:1].isupper() and first[1:].islower():
        text = text[0].lower() + text[1:]  # "Dataset directory" → "dataset directory", not "DART"
    default = _default(f)
    if default is not dataclasses.MISSING and default is not None and not isinstance(default, bool):
        text = f"{text} (default: {default})"
    return text.replace("%", "%%")  # argparse formats help with %
