"""The hardened YAML loader: unique keys, scalar keys, bounded depth, nodes and aliases.

PyYAML's safe loader with what a spec from anyone needs besides: a key given twice is an error
(not the last one silently winning), and a document's size is bounded while it is composed and
with every alias expanded, before anything walks it (`limits`). Errors name the line and column.
"""

from __future__ import annotations

import yaml

from ..errors import SpecError
from . import limits
from .expressions import clip, show


class _LimitError(yaml.MarkedYAMLError):
    """A YAML document beyond the limits of `limits` (depth, nodes, aliases)."""


class _UniqueKeyLoader(yaml.SafeLoader):
    """PyYAML's safe loader, except that a key given twice in one mapping is an error, keys are
    scalars, and the document is bounded in depth, nodes and aliases (`limits`) while it is
    composed, before anything walks it."""

    def __init__(self, stream):
        super().__init__(stream)
        self._depth = self._nodes = self._aliases = 0

    def compose_node(self, parent, index):
        mark = self.peek_event().start_mark
        if self.check_event(yaml.AliasEvent):
            self._aliases += 1
            if self._aliases > limits.MAX_YAML_ALIASES:
                raise _LimitError(
                    None, None, f"more than {limits.MAX_YAML_ALIASES} aliases (*name)", mark
                )
        self._nodes += 1
        if self._nodes > limits.MAX_YAML_NODES:
            raise _LimitError(None, None, f"more than {limits.MAX_YAML_NODES} YAML nodes", mark)
        self._depth += 1
        if self._depth > limits.MAX_YAML_DEPTH:  # PyYAML recurses: RecursionError near 900
            raise _LimitError(
                None, None, f"collections nested more than {limits.MAX_YAML_DEPTH} deep", mark
            )
        try:
            return super().compose_node(parent, index)
        finally:
            self._depth -= 1

    def construct_mapping(self, node, deep=False):
        seen = set()
        for key_node, _ in node.value:
            if not isinstance(key_node, yaml.ScalarNode):  # a list key: unhashable
                kind = "list" if isinstance(key_node, yaml.SequenceNode) else "mapping"
                raise yaml.constructor.ConstructorError(
                    None, None, f"a mapping key must be a name, found a {kind}", key_node.start_mark
                )
            key = self.construct_object(key_node, deep=deep)
            if isinstance(key, str | int | float | bool) and key in seen:
                raise yaml.constructor.ConstructorError(
                    None, None, f"duplicate key {show(key)}", key_node.start_mark
                )
            seen.add(key)
        return super().construct_mapping(node, deep=deep)

    def construct_yaml_int(self, node):
        # Python refuses to convert more than 4300 digits (ValueError); far fewer are a number
        text = self.construct_scalar(node)
        if len(text) > limits.MAX_NUMBER_CHARS:
            raise yaml.constructor.ConstructorError(
                None,
                None,
                f"an integer of {len(text)} characters (at most {limits.MAX_NUMBER_CHARS})",
                node.start_mark,
            )
        return super().construct_yaml_int(node)

    def construct_object(self, node, deep=False):
        # a constructor's own ValueError (a date like 2001-02-30) gets the node's position
        try:
            return super().construct_object(node, deep=deep)
        except (ValueError, OverflowError) as exc:
            raise yaml.constructor.ConstructorError(
                None, None, f"a value cannot be read ({clip(str(exc), 80)})", node.start_mark
            ) from None


_UniqueKeyLoader.add_constructor("tag:yaml.org,2002:int", _UniqueKeyLoader.construct_yaml_int)


def _reader_position(text: str, position: int) -> str:
    """`line L, column C` of a character offset (PyYAML's reader reports only the offset)."""
    before = text[:position]
    line = before.count("\n") + 1
    return f"line {line}, column {position - (before.rfind(chr(10)) + 1) + 1}"


def _check_expanded_size(root: yaml.Node) -> None:
    """The node count with every alias expanded, without expanding: aliases share nodes, so
    this counts each shared node once per use, bottom-up and iteratively; a cycle (`&a [*a]`) is
    an error."""
    size: dict[int, int] = {}
    entered: set[int] = set()
    stack: list[tuple[yaml.Node, bool]] = [(root, False)]
    while stack:
        node, children_done = stack.pop()
        if isinstance(node, yaml.MappingNode):
            children = [n for pair in node.value for n in pair]
        elif isinstance(node, yaml.SequenceNode):
            children = list(node.value)
        else:
            children = []
        if children_done:
            size[id(node)] = total = 1 + sum(size[id(c)] for c in children)
            if total > limits.MAX_YAML_NODES:
                raise _LimitError(
                    None,
                    None,
                    f"more than {limits.MAX_YAML_NODES} YAML nodes with aliases expanded",
                    node.start_mark,
                )
            continue
        if id(node) in size:
            continue
        if id(node) in entered:  # entered and not finished: an ancestor of itself
            raise _LimitError(
                None, None, "a recursive alias (a node inside itself)", node.start_mark
            )
        entered.add(id(node))
        stack.append((node, True))
        stack.extend((c, False) for c in children if id(c) not in size)


def _construct(text: str):
    loader = _UniqueKeyLoader(text)
    try:
        node = loader.get_single_node()
        if node is None:
            return None
        _check_expanded_size(node)
        return loader.construct_document(node)
    finally:
        loader.dispose()


def load_yaml(text: str, path: str):
    """The document's tree; raises SpecError naming the line and column of what is wrong."""
    try:
        return _construct(text)  # safe: a SafeLoader subclass
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f"line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
        if isinstance(exc, yaml.reader.ReaderError):  # a character YAML does not allow
            where = _reader_position(text, exc.position)
            problem = (
                f"the character U+{exc.character:04X} is not allowed in YAML (control "
                "characters other than tab and newline); remove it"
                if isinstance(exc.character, int)
                else "invalid text"
            )
        if isinstance(exc, _LimitError):
            kind, problem = "YAML too large", f"{problem} (see Limits in docs/spec-format.md)"
        elif isinstance(exc, yaml.constructor.ConstructorError):
            kind = "YAML error"
        else:
            kind = "YAML syntax error"
        raise SpecError(path, where, f"{kind}: {clip(problem)}") from None
    except (ValueError, OverflowError) as exc:  # a constructor's own: a date like 2001-02-30
        raise SpecError(
            path,
            "",
            f"YAML error: a value cannot be read ({type(exc).__name__}: {clip(str(exc))})",
        ) from None
