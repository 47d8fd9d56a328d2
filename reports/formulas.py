"""The names a derived number's formula on a teaching page may use, and its evaluation.

The page builder (reports/pagekit.py) computes a derived number with evaluate() and records the
formula; tests/report_check.py recomputes it with the same names from the re-read sources.
"""
import math


def polygon_area(xs, ys):
    """The area of the polygon with vertices (xs[i], ys[i]) in order (shoelace)."""
    n = len(xs)
    return 0.5 * abs(sum(xs[i] * ys[(i + 1) % n] - xs[(i + 1) % n] * ys[i] for i in range(n)))


def slope(xs, ys):
    """The least-squares slope of ys against xs."""
    n = len(xs)
    mx, my = sum(xs) / n, sum(ys) / n
    return (sum((x - mx) * (y - my) for x, y in zip(xs, ys))
            / sum((x - mx) ** 2 for x in xs))


# The names a derived number's formula may use (tests/report_check.py evaluates with these).
FORMULA_NAMES = {name: getattr(math, name) for name in
                 ("sqrt", "log", "log10", "exp", "sin", "cos", "atan", "atan2", "pi", "hypot")}
FORMULA_NAMES.update(abs=abs, min=min, max=max, sum=sum, len=len, range=range, zip=zip,
                     polygon_area=polygon_area, slope=slope)


def evaluate(expr, values):
    """The formula's value; the names are globals, so that comprehensions in it see them."""
    return eval(expr, {"__builtins__": {}, **FORMULA_NAMES, **values})  # noqa: S307
