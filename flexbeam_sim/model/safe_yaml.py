"""
Read small YAML files that anyone on the ROS graph may name, with bounds.

A scene path can be set at run time by any peer, so reading it must never
block, exhaust memory or recurse without limit, and a refusal must never
echo the file's content back to the caller:

- only regular files are read (a FIFO, a device or a directory is refused
  before a byte is read: the file is opened non-blocking and checked by
  its descriptor, so nothing can be swapped in between);
- at most MAX_BYTES are read;
- the document nests at most MAX_DEPTH levels, and with every alias
  expanded it holds at most MAX_NODES nodes (a billion-laughs document is
  a few lines of aliases);
- errors say what and where (line and column), never the text there.
"""
from __future__ import annotations

import os
import stat

import yaml

MAX_BYTES = 64 * 1024
MAX_DEPTH = 32
MAX_NODES = 10_000


class FileRefused(ValueError):
    """The file cannot be read or parsed within the bounds; the message says why and where."""


class _TooComplex(yaml.YAMLError):

    def __init__(self, reason, mark=None):
        super().__init__(reason)
        self.reason, self.mark = reason, mark


class BoundedLoader(yaml.SafeLoader):
    """SafeLoader that refuses deep nesting while composing (before any recursion limit)."""

    def __init__(self, stream):
        super().__init__(stream)
        self._depth = 0

    def compose_node(self, parent, index):
        self._depth += 1
        try:
            if self._depth > MAX_DEPTH:
                raise _TooComplex(f'nests deeper than {MAX_DEPTH} levels',
                                  self.peek_event().start_mark)
            return super().compose_node(parent, index)
        finally:
            self._depth -= 1


def _expanded_size(root) -> int:
    """Node count with every alias expanded; refuses a recursive alias."""
    sizes = {}
    in_progress = set()
    stack = [(root, False)]
    while stack:
        node, children_done = stack.pop()
        key = id(node)
        if key in sizes:
            continue
        if isinstance(node, yaml.ScalarNode):
            sizes[key] = 1
            continue
        children = [item for pair in node.value for item in pair] \
            if isinstance(node, yaml.MappingNode) else list(node.value)
        if children_done:
            in_progress.discard(key)
            sizes[key] = 1 + sum(sizes[id(child)] for child in children)
            if sizes[key] > MAX_NODES:
                raise _TooComplex(f'expands to more than {MAX_NODES} values (aliases)',
                                  node.start_mark)
            continue
        if key in in_progress:
            raise _TooComplex('holds a recursive alias', node.start_mark)
        in_progress.add(key)
        stack.append((node, True))
        for child in children:
            if id(child) in in_progress:
                raise _TooComplex('holds a recursive alias', child.start_mark)
            if id(child) not in sizes:
                stack.append((child, False))
    return sizes[id(root)]


def read_text(path, what: str = 'file') -> str:
    """Return the text of a regular file of at most MAX_BYTES; FileRefused otherwise."""
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | getattr(os, 'O_CLOEXEC', 0))
    except OSError as err:
        raise FileRefused(f'{path}: cannot read {what} ({err.strerror})') from None
    try:
        info = os.fstat(fd)
        if not stat.S_ISREG(info.st_mode):
            kind = ('a directory' if stat.S_ISDIR(info.st_mode) else
                    'a FIFO' if stat.S_ISFIFO(info.st_mode) else
                    'a device' if stat.S_ISCHR(info.st_mode) or stat.S_ISBLK(info.st_mode) else
                    'not a regular file')
            raise FileRefused(f'{path}: refused as {what}: it is {kind}, '
                              'not a regular file')
        if info.st_size > MAX_BYTES:
            raise FileRefused(f'{path}: refused as {what}: {info.st_size} bytes, '
                              f'more than the {MAX_BYTES} a {what} may have')
        with os.fdopen(fd, 'rb', closefd=True) as stream:
            fd = None
            data = stream.read(MAX_BYTES + 1)
    except OSError as err:
        raise FileRefused(f'{path}: cannot read {what} ({err.strerror})') from None
    finally:
        if fd is not None:
            os.close(fd)
    if len(data) > MAX_BYTES:      # grew while we looked
        raise FileRefused(f'{path}: refused as {what}: more than {MAX_BYTES} bytes')
    try:
        return data.decode('utf-8')
    except UnicodeDecodeError as err:
        raise FileRefused(f'{path}: refused as {what}: not UTF-8 text '
                          f'(byte {err.start})') from None


def _flow_depth_problem(text):
    """
    Find where flow brackets nest deeper than MAX_DEPTH (line, column), else None.

    Quoted text and comments are skipped.

    PyYAML's scanner looks up to 1024 characters ahead at every opening
    bracket, so a document of nothing but brackets takes seconds to reach
    the composer's depth check: this pass refuses it first.
    """
    depth, quote, line, column = 0, '', 1, 0
    comment = False
    for char in text:
        column += 1
        if char == '\n':
            line, column, comment = line + 1, 0, False
            continue
        if comment:
            continue
        if quote:
            if char == quote:
                quote = ''
        elif char in '\'"':
            quote = char
        elif char == '#':
            comment = True
        elif char in '[{':
            depth += 1
            if depth > MAX_DEPTH:
                return line, column
        elif char in ']}':
            depth = max(0, depth - 1)
    return None


def load(path, what: str = 'file'):
    """Parse a bounded YAML file; every failure is a FileRefused naming the place."""
    text = read_text(path, what)
    deep = _flow_depth_problem(text)
    if deep is not None:
        raise FileRefused(f'{path}: refused as {what}: it nests deeper than {MAX_DEPTH} levels '
                          f'(line {deep[0]}, column {deep[1]})')
    loader = BoundedLoader(text)
    try:
        node = loader.get_single_node()
        if node is None:
            return None
        _expanded_size(node)
        return loader.construct_document(node)
    except _TooComplex as err:
        raise FileRefused(f'{path}: refused as {what}: it {err.reason}{_where(err.mark)}') \
            from None
    except yaml.MarkedYAMLError as err:
        # problem texts are PyYAML's own; the snippet of the file it would quote is left out
        problem = str(err.problem or err.context or 'syntax error')[:80]
        raise FileRefused(f'{path}: not valid YAML: {problem}'
                          f'{_where(err.problem_mark or err.context_mark)}') from None
    except (yaml.YAMLError, ValueError, TypeError, RecursionError) as err:
        # ValueError: e.g. an integer with more digits than Python converts
        raise FileRefused(f'{path}: not valid YAML ({type(err).__name__})') from None
    finally:
        loader.dispose()


def _where(mark) -> str:
    return f' (line {mark.line + 1}, column {mark.column + 1})' if mark is not None else ''


def describe_value(value) -> str:
    """Show a value from a file as a refusal may: numbers and booleans, else only the type."""
    if isinstance(value, bool):
        return str(value).lower()
    if isinstance(value, (int, float)):
        text = f'{value:g}' if isinstance(value, float) else str(value)
        return text if len(text) <= 24 else f'a {len(text)}-digit number'
    if value is None:
        return 'nothing'
    if isinstance(value, str):
        return f'a text of {len(value)} characters'
    if isinstance(value, dict):
        return 'a mapping'
    if isinstance(value, list):
        return 'a list'
    return f'a {type(value).__name__}'


def key_name(key) -> str:
    """Quote a key from a file as a refusal may: a short name, else its type."""
    if isinstance(key, str) and len(key) <= 40 and key.isprintable():
        return key
    return describe_value(key)
