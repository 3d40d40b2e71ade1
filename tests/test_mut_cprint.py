"""The C99 printers of ``bondgraph.codegen.cprint`` against sympy's exact values: each kind of
node (sums, products with a sign and a denominator, integer powers up to and beyond four,
negative powers, square roots, rationals and integers up to and beyond 2**53, pi, e, Heaviside
with its value at zero, functions handed to sympy's printer) is printed by the direct printer,
by sympy's printer and through ``body`` with and without common subexpressions, compiled once
with the system's C compiler and evaluated at several points; the statements ``body`` writes
(rows, operator, temporaries) and every error message, whole."""

from __future__ import annotations

import ctypes
import re
import shutil
import subprocess

import pytest
import sympy

from bondgraph.codegen.cprint import CodegenError, CPrinter, body, check, fast_print

x, y = sympy.symbols("x y", real=True)
NAMES = {x: "v[0]", y: "v[1]"}
H = sympy.Rational(1, 2)

EXPRS = [
    x + y, x * y, -x, -x * y, x / y, 3 * x / (y ** 2), x ** 2, x ** 3, x ** 4, x ** 5, x ** 7,
    x ** -2, x ** -3, x ** -4, x ** -6, (x + y) ** 2, (x + y) ** -2, sympy.sqrt(x + 2),
    sympy.Rational(3, 7) * x, sympy.Integer(5) + 0 * x, sympy.Rational(-5, 3) * y,
    x + sympy.Integer(2) ** 60, x * sympy.Rational(1, 2 ** 60), x + sympy.Rational(2 ** 55, 3),
    x ** sympy.Rational(3, 2), sympy.sin(x) * y, sympy.exp(x) * sympy.pi, sympy.E * x,
    sympy.Heaviside(x), sympy.Heaviside(x, sympy.Rational(1, 4)), sympy.tanh(x / y),
    sympy.Abs(x - y), sympy.Piecewise((x, x > y), (y ** 2, True)),
    sympy.Float(0.1) * x + sympy.Float(2.5e-7), x ** 2 * y ** -3 * sympy.Rational(2, 9),
    -x / (y ** 5), (x * y) ** 4 + sympy.cos(x * y) ** 2 + sympy.cos(x * y),
    1 / (x * y), -1 / (x * y ** 2), sympy.Rational(3, 2) / (x ** 3 * y),
]
POINTS = [(0.7, 1.3), (-1.1, 0.4), (2.0, -3.0), (0.0, 1.0)]


def _c_file() -> str:
    pr = CPrinter(NAMES)
    lines = ["#include <math.h>"]
    for k, e in enumerate(EXPRS):
        lines.append(f"double fast_{k}(const double *v) {{ return {fast_print(e, pr)}; }}")
        lines.append(f"double sym_{k}(const double *v) {{ return {CPrinter(NAMES).doprint(e)}; }}")
        for cse in (False, True):
            b = body([e, 2 * e], "out", NAMES, "test", "printer", cse)
            lines.append(f"void body_{k}_{int(cse)}(const double *v, double *out) {{\n{b}\n}}")
    check(pr, "test", "printer")
    return "\n".join(lines) + "\n"


def _compile(tmp_path) -> ctypes.CDLL:  # type: ignore[no-untyped-def]
    cc = shutil.which("cc") or shutil.which("gcc")
    if cc is None:
        pytest.skip("no C compiler (cc or gcc) on PATH")
    src, so = tmp_path / "printed.c", tmp_path / "printed.so"
    src.write_text(_c_file())
    subprocess.run([cc, "-std=c99", "-O0", "-shared", "-fPIC", "-Werror=implicit-function-"
                    "declaration", "-o", str(so), str(src), "-lm"], check=True,
                   capture_output=True)
    return ctypes.CDLL(str(so))


def _exact(e: sympy.Expr, px: float, py: float) -> float | None:
    """sympy's value at 30 digits; None where the expression is not a finite real there."""
    v = e.subs({x: sympy.Float(px, 30), y: sympy.Float(py, 30)}).evalf(30)
    return float(v) if v.is_real and v.is_finite else None


def test_every_printed_expression_computes_the_exact_value(tmp_path) -> None:  # type: ignore[no-untyped-def]
    """All expressions printed and compiled in one test (one compiler run), each checked at
    every point where it is a finite real."""
    lib = _compile(tmp_path)
    arr = ctypes.c_double * 2
    for k, e in enumerate(EXPRS):
        for px, py in POINTS:
            want = _exact(e, px, py)
            if want is None:
                continue
            v = arr(px, py)
            out = arr(0.0, 0.0)
            got = {}
            for kind in ("fast", "sym"):
                f = getattr(lib, f"{kind}_{k}")
                f.restype = ctypes.c_double
                got[kind] = f(v)
            for cse in (0, 1):
                getattr(lib, f"body_{k}_{cse}")(v, out)
                got[f"body{cse}"] = out[0]
                assert out[1] == pytest.approx(2 * want, rel=1e-14, abs=1e-300), (e, px, py)
            for kind, g in got.items():
                assert g == pytest.approx(want, rel=1e-14, abs=1e-300), (e, kind, px, py)


def test_numbers_are_printed_as_exact_double_literals() -> None:
    pr = CPrinter(NAMES)
    assert fast_print(sympy.Integer(3), pr) == "3.0"
    assert fast_print(sympy.Integer(-7), pr) == "-7.0"
    assert fast_print(sympy.Integer(2 ** 53 - 1), pr) == repr(float(2 ** 53 - 1))
    assert fast_print(sympy.Rational(3, 7), pr) == "(3.0/7.0)"
    assert fast_print(sympy.Rational(-1, 2 ** 52), pr) == f"(-1.0/{float(2 ** 52)!r})"
    # beyond 2**53 a double cannot hold the integer: sympy's printer writes it whole
    assert fast_print(sympy.Integer(2 ** 60), pr) == CPrinter(NAMES).doprint(sympy.Integer(2 ** 60))
    assert fast_print(sympy.Integer(2 ** 53), pr) == CPrinter(NAMES).doprint(sympy.Integer(2 ** 53))
    r = sympy.Rational(1, 2 ** 53)
    assert fast_print(r, pr) == CPrinter(NAMES).doprint(r)
    r = sympy.Rational(2 ** 53, 3)
    assert fast_print(r, pr) == CPrinter(NAMES).doprint(r)
    assert CPrinter(NAMES).doprint(sympy.pi) == "3.141592653589793238462643383279502884"
    assert CPrinter(NAMES).doprint(sympy.E) == "2.718281828459045235360287471352662498"


def test_powers_are_products_up_to_four_and_pow_beyond() -> None:
    pr = CPrinter(NAMES)
    assert fast_print(x, pr) == "v[0]"
    assert fast_print(x ** 2, pr) == "(v[0]*v[0])"
    assert fast_print(x ** 4, pr) == "(v[0]*v[0]*v[0]*v[0])"
    assert fast_print(x ** 5, pr) == "pow(v[0], 5.0)"
    assert fast_print(x ** -3, pr) == "(1.0/(v[0]*v[0]*v[0]))"
    assert fast_print(x / y ** 2, pr) == "(v[0]/((v[1]*v[1])))"
    assert fast_print(-x / y, pr) == "(-v[0]/(v[1]))"
    assert fast_print(1 / y, pr) == "(1.0/v[1])"
    assert fast_print(sympy.sqrt(x), pr) == "sqrt(v[0])"
    assert CPrinter(NAMES).doprint(x ** 3) == "((v[0])*(v[0])*(v[0]))"
    assert CPrinter(NAMES).doprint(x ** -2) == "(1.0/((v[0])*(v[0])))"
    assert CPrinter(NAMES).doprint((x + y) ** 2) == "((v[0] + v[1])*(v[0] + v[1]))"
    assert CPrinter(NAMES).doprint(x ** 4) == "((v[0])*(v[0])*(v[0])*(v[0]))"
    assert CPrinter(NAMES).doprint(x ** -4) == "(1.0/((v[0])*(v[0])*(v[0])*(v[0])))"
    assert fast_print(1 / (x * y), pr) == "(1.0/(v[0]*v[1]))"
    assert fast_print(-1 / (x * y ** 2), pr) == "(-1.0/(v[0]*(v[1]*v[1])))"
    assert CPrinter(NAMES).doprint(x ** 5) == "pow(v[0], 5)"
    assert CPrinter(NAMES).doprint(x ** -5) == "pow(v[0], -5)"
    assert CPrinter(NAMES).doprint(sympy.Heaviside(x)) == \
        "((v[0]) > 0 ? 1.0 : ((v[0]) < 0 ? 0.0 : 0.5))"
    assert CPrinter(NAMES).doprint(sympy.Heaviside(x, 1)) == \
        "((v[0]) > 0 ? 1.0 : ((v[0]) < 0 ? 0.0 : 1.0))"


def test_body_rows_operator_and_temporaries() -> None:
    assert body([], "out", NAMES, "rhs", "sys", True) == ""
    assert body([x, y], "out", NAMES, "rhs", "sys", False) == "out[0] = v[0];\nout[1] = v[1];"
    assert body([x, y ** 2], "d", NAMES, "rhs", "sys", False, rows=["i", 3], op="+=") == \
        "d[i] += v[0];\nd[3] += ((v[1])*(v[1]));"
    e = sympy.sin(x * y)
    got = body([e + x, e * y], "out", NAMES, "rhs", "sys", True)
    assert got.splitlines() == ["const double cse_0 = sin(v[0]*v[1]);",
                                "out[0] = cse_0 + v[0];", "out[1] = cse_0*v[1];"]
    assert "cse_" not in body([e + x, e * y], "out", NAMES, "rhs", "sys", False)


def _full(text: str) -> str:
    return "^" + re.escape(text) + "$"


def test_unknown_symbols_and_functions_are_errors_naming_the_system_and_the_part() -> None:
    z, w = sympy.symbols("z w")
    with pytest.raises(CodegenError, match=_full(
            "system 'sys': the rhs uses ['w', 'z'], which are not states, inputs or "
            "parameters; declare them as Parameters or Inputs of the model")):
        body([x + z + w], "out", NAMES, "rhs", "sys", False)
    f = sympy.Function("f")
    with pytest.raises(CodegenError, match=_full(
            "system 'sys': the output uses ['f'], which have no C99 equivalent in the printer; "
            "rewrite them with elementary functions")):
        body([f(x) + 1], "out", NAMES, "output", "sys", True)
    with pytest.raises(CodegenError, match=_full(
            "system 'sys': the rhs uses ['zeta'], which have no C99 equivalent in the printer; "
            "rewrite them with elementary functions")):    # collected, not raised by sympy
        body([sympy.zeta(x) + x], "out", NAMES, "rhs", "sys", False)
    pr = CPrinter(NAMES)
    assert fast_print(z, pr) == "__unknown__" and pr.unknown == {"z"}
    d = sympy.Dummy("u")
    assert CPrinter({d: "u[0]"}).doprint(d + 1) == "u[0] + 1"
    assert CPrinter({}).doprint(f(x)) == "__unsupported__"
    tail = ("); use functions with a C99 equivalent (exp, sin, tanh, Abs, sign, Heaviside, "
            "Piecewise, ...)")
    with pytest.raises(CodegenError, match="^" + re.escape(
            "system 'sys': cannot print the rhs as C (ValueError: ") + ".+" + re.escape(tail)
            + "$"):   # (sympy's own message in the middle)
        body([sympy.Piecewise((x, x > 0))], "out", NAMES, "rhs", "sys", False)
    check(CPrinter(NAMES), "rhs", "sys")                      # nothing met: no error
