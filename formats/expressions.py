"""Arithmetic from a file, without `eval`: `"(a3 + a4 - 2 * a5) / 3"` becomes a SymPy
expression in the file's parameters, and nothing else can.

`sympy.sympify` evaluates its argument as Python (SymPy's documentation says so), so a file
could run any code through it. Here the text is parsed by Python's `ast` in expression mode,
every node is checked against a whitelist, and the SymPy objects are built from the tree:

- numbers (integers and decimals), the names given by the caller (the file's parameters);
- `+ - * /`, unary `+ -`, parentheses;
- `**` with a constant exponent of at most `MAX_EXPONENT` in size;
- `sqrt(...)` of one argument.

Limits bound the work before any is done: `MAX_LENGTH` characters, `MAX_DEPTH` levels of the
tree, `MAX_NODES` nodes, numbers of at most `MAX_MAGNITUDE` in size. Numbers are built as
SymPy builds them (`Integer`, and `Float` from the literal's own digits), so a shipped
description derives to the same bytes as before.
"""

from __future__ import annotations

import ast
from collections.abc import Mapping

import sympy as sp

from formats.errors import InputError

MAX_LENGTH = 400
MAX_DEPTH = 24
MAX_NODES = 200
MAX_EXPONENT = 8
MAX_MAGNITUDE = 1e15
FUNCTIONS = {"sqrt": sp.sqrt}
_BINARY = {ast.Add: lambda a, b: a + b, ast.Sub: lambda a, b: a - b,
           ast.Mult: lambda a, b: a * b, ast.Div: lambda a, b: a / b}
_UNARY = {ast.UAdd: lambda a: +a, ast.USub: lambda a: -a}
_WORDS = {ast.BoolOp: "and/or", ast.Compare: "a comparison", ast.Attribute: "an attribute (.)",
          ast.Subscript: "indexing ([])", ast.Lambda: "lambda", ast.IfExp: "if/else",
          ast.List: "a list", ast.Tuple: "a tuple", ast.Dict: "a table", ast.Set: "a set",
          ast.NamedExpr: ":=", ast.JoinedStr: "an f-string", ast.Starred: "*"}


def parse(text: object, names: Mapping[str, sp.Symbol], role: str) -> sp.Expr:
    """The expression `text` (a string, or a number as TOML gives it) in the symbols `names`;
    `role` ("body s mass") names it in messages. Raises InputError for anything else."""
    source = _source(text, role)
    try:
        tree = ast.parse(source, mode="eval")
    except (SyntaxError, ValueError, RecursionError, MemoryError):
        raise InputError(f"{role} {source!r} is not an arithmetic expression") from None
    _check_size(tree, source, role)
    expr = _Builder(source, names, role).build(tree.body)
    if any(not _finite(atom) for atom in expr.atoms(sp.Number)):
        raise InputError(f"{role} {source!r} holds a number too large for a double")
    return expr


def _finite(number: sp.Number) -> bool:
    try:
        return abs(float(number)) < 1e300
    except (OverflowError, TypeError):
        return False


def _source(text: object, role: str) -> str:
    if isinstance(text, bool) or not isinstance(text, str | int | float):
        raise InputError(f"{role} must be an expression in quotes or a number, "
                         f"got {type(text).__name__} {text!r}")
    source = text if isinstance(text, str) else repr(text)
    if not source.strip():
        raise InputError(f"{role} is empty; give an expression such as \"m_s\" or \"1.5\"")
    if len(source) > MAX_LENGTH:
        raise InputError(f"{role} is {len(source)} characters long; at most {MAX_LENGTH}")
    return source.strip()


def _check_size(tree: ast.AST, source: str, role: str) -> None:
    nodes = list(ast.walk(tree))
    if len(nodes) > MAX_NODES:
        raise InputError(f"{role} {source!r} has {len(nodes)} terms and operators; "
                         f"at most {MAX_NODES}")
    depth, level = 0, [tree]
    while level:
        depth += 1
        if depth > MAX_DEPTH:
            raise InputError(f"{role} {source!r} nests deeper than {MAX_DEPTH} levels")
        level = [child for node in level for child in ast.iter_child_nodes(node)]


class _Builder:
    def __init__(self, source: str, names: Mapping[str, sp.Symbol], role: str):
        self.source, self.names, self.role = source, names, role

    def fail(self, what: str) -> InputError:
        return InputError(f"{self.role} {self.source!r}: {what}; allowed are numbers, the "
                          f"parameters' names, + - * / ** (constant exponent), parentheses "
                          f"and {', '.join(FUNCTIONS)}()")

    def build(self, node: ast.AST) -> sp.Expr:
        if isinstance(node, ast.Constant):
            return self.number(node)
        if isinstance(node, ast.Name):
            return self.name(node.id)
        if isinstance(node, ast.UnaryOp) and type(node.op) in _UNARY:
            return _UNARY[type(node.op)](self.build(node.operand))
        if isinstance(node, ast.BinOp) and type(node.op) in _BINARY:
            return _BINARY[type(node.op)](self.build(node.left), self.build(node.right))
        if isinstance(node, ast.BinOp) and isinstance(node.op, ast.Pow):
            return self.build(node.left) ** self.exponent(node.right)
        if isinstance(node, ast.Call):
            return self.call(node)
        word = _WORDS.get(type(node), f"{type(node).__name__} syntax")
        raise self.fail(f"{word} is not allowed")

    def number(self, node: ast.Constant) -> sp.Expr:
        value = node.value
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise self.fail(f"{value!r} is not a number")
        if not abs(value) <= MAX_MAGNITUDE:
            raise self.fail(f"the number {value!r} is larger than {MAX_MAGNITUDE:g}")
        if isinstance(value, int):
            return sp.Integer(value)
        # From the literal's digits, as sympify makes it, so derived bytes stay the same.
        return sp.Float(ast.get_source_segment(self.source, node) or repr(value))

    def name(self, name: str) -> sp.Symbol:
        if name not in self.names:
            raise InputError(f"{self.role} {self.source!r} uses the unknown name {name!r}; "
                             f"names are the parameters ({', '.join(self.names)})")
        return self.names[name]

    def exponent(self, node: ast.AST) -> sp.Expr:
        sign = 1
        if isinstance(node, ast.UnaryOp) and type(node.op) in _UNARY:
            sign, node = (-1 if isinstance(node.op, ast.USub) else 1), node.operand
        if not isinstance(node, ast.Constant) or isinstance(node.value, bool) \
                or not isinstance(node.value, int | float) or abs(node.value) > MAX_EXPONENT:
            raise self.fail(f"an exponent must be a number of at most {MAX_EXPONENT} in size")
        return sign * self.number(node)

    def call(self, node: ast.Call) -> sp.Expr:
        function = node.func.id if isinstance(node.func, ast.Name) else None
        if function not in FUNCTIONS or len(node.args) != 1 or node.keywords:
            raise self.fail("only sqrt(x) of one argument may be called")
        return FUNCTIONS[function](self.build(node.args[0]))
