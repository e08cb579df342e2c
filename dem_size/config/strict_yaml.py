"""The YAML dialect of material and study files and of ``--set`` values.

PyYAML's safe loader with three changes, so that a file means what it reads as
and a small file cannot ask for unbounded work:

- numbers follow the YAML 1.2 rule: ``1e9``, ``5e-1`` and ``1e2`` are floats
  (YAML 1.1 reads them as strings);
- aliases (``*name``) are refused: these files are a few lines long, and an
  alias is how a few hundred bytes expand into gigabytes ("billion laughs");
- a key given twice in one mapping is refused (YAML 1.1 lets the last one win).

`quote` is how every message shows a value a person wrote: its repr, cut to
about 80 characters.
"""

from __future__ import annotations

import re
import reprlib
from typing import Any

import yaml
from yaml.constructor import ConstructorError
from yaml.events import AliasEvent

QUOTE_LIMIT = 80

_FLOAT_TAG = "tag:yaml.org,2002:float"
# YAML 1.2 core schema floats, except the plain integers (which stay ints):
# a point or an exponent, or .inf / .nan
_FLOAT_12 = re.compile(r"""^(?:[-+]?(?:[0-9]+\.[0-9]*|\.[0-9]+)(?:[eE][-+]?[0-9]+)?
                          |[-+]?[0-9]+[eE][-+]?[0-9]+
                          |[-+]?\.(?:inf|Inf|INF)
                          |\.(?:nan|NaN|NAN))$""", re.X)

_REPR = reprlib.Repr()
_REPR.maxstring = _REPR.maxother = QUOTE_LIMIT
_REPR.maxlist = _REPR.maxtuple = _REPR.maxdict = _REPR.maxset = 8
_REPR.maxlevel = 3


def quote(value: Any, limit: int = QUOTE_LIMIT) -> str:
    """``repr(value)`` in at most ``limit`` characters (a longer one ends in
    '...'); the work is bounded whatever the value's size."""
    text = _REPR.repr(value)
    return text if len(text) <= limit else text[:limit - 3] + "..."


class StrictLoader(yaml.SafeLoader):
    """SafeLoader with YAML 1.2 floats, no aliases and no duplicate keys."""

    def compose_node(self, parent, index):
        if self.check_event(AliasEvent):
            event = self.peek_event()
            raise ConstructorError(
                None, None, f"alias *{event.anchor} is not allowed in dem-size files "
                "(write the value out)", event.start_mark)
        return super().compose_node(parent, index)

    def construct_mapping(self, node, deep=False):
        if isinstance(node, yaml.MappingNode):
            seen = set()
            for key_node, _ in node.value:
                key = self.construct_object(key_node, deep=True)
                try:
                    duplicate = key in seen
                except TypeError:  # an unhashable key: SafeLoader refuses it itself
                    continue
                if duplicate:
                    raise ConstructorError(None, None, f"key {quote(key)} is given twice",
                                           key_node.start_mark)
                seen.add(key)
        return super().construct_mapping(node, deep)


StrictLoader.yaml_implicit_resolvers = {
    first: [(tag, rx) for tag, rx in resolvers if tag != _FLOAT_TAG]
    for first, resolvers in yaml.SafeLoader.yaml_implicit_resolvers.items()}
# after the int resolver of each first character, so that '12' stays an int
StrictLoader.add_implicit_resolver(_FLOAT_TAG, _FLOAT_12, list("-+0123456789."))


def load(text: str) -> Any:
    """Parse YAML text in the dialect above (raises yaml.YAMLError)."""
    return yaml.load(text, Loader=StrictLoader)
