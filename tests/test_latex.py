"""Reading the notes' LaTeX (quadgen.latex, derivation/notes.py): the parser's pitfalls, and the
parse of the notes checked against hand transcriptions typed from the printed equations."""

import pytest
import sympy as sp

from derivation import notes
from derivation import quadrotor as q
from quadgen.latex import LatexError, matrix_cells, parse, parse_matrix

c1, c2, c3 = (sp.cos(a) for a in (q.theta1, q.theta2, q.theta3))
s1, s2, s3 = (sp.sin(a) for a in (q.theta1, q.theta2, q.theta3))


@pytest.fixture(scope="module")
def table(model):
    return notes.symbols(model)


def test_subscript_before_parenthesis_is_a_product_not_a_call(table, model):
    expr = parse(r"w_2w_3(J_3 - J_2)", table, "test")
    assert expr == q.w2 * q.w3 * (q.J3 - q.J2)
    sigma = model.symbols("sigma")
    assert parse(r"k_m((\sigma_2)^2 - (\sigma_1)^2)", table, "test") == q.k_m * (sigma[1] ** 2 - sigma[0] ** 2)


def test_overline_reads_as_a_nominal_name():
    bar = sp.Symbol("c3bar")
    assert parse(r"\overline{c_3}", {"c3bar": bar}, "test") == bar


def test_unknown_symbol_is_an_error_naming_the_place(table):
    with pytest.raises(LatexError, match=r"1\.9, τ: unknown symbol 'x'"):
        parse(r"x + u_1", table, "1.9, τ")


def test_unparsable_text_is_an_error_naming_the_place(table):
    with pytest.raises(LatexError, match="1.9"):
        parse(r"\frac{u_1", table, "1.9")


def test_trailing_ampersand_is_dropped_and_ragged_rows_refused(table):
    assert [len(row) for row in matrix_cells(notes.W)] == [4, 4, 4, 4]
    with pytest.raises(LatexError, match="rows of different lengths"):
        parse_matrix(r"\begin{bmatrix} 1&2\\ 3 \end{bmatrix}", table, "test")


# Typed by hand from the printed notes, term by term, independent of the parser.
HAND = {
    3: -q.u4 / q.m * (c1 * s2 * c3 + s1 * s3),
    4: -q.u4 / q.m * (s1 * s2 * c3 - c1 * s3),
    5: -q.u4 / q.m * (c2 * c3) + q.g,
    6: s3 / c2 * q.w2 + c3 / c2 * q.w3,
    8: q.w1 + s2 * s3 / c2 * q.w2 + s2 * c3 / c2 * q.w3,
    9: (q.u1 - q.w2 * q.w3 * (q.J3 - q.J2)) / q.J1,
    11: (q.u3 - q.w1 * q.w2 * (q.J2 - q.J1)) / q.J3,
}


def test_equations_of_motion_parse_as_printed(model, table):
    parsed = notes.parse_equations(notes.EQUATIONS_OF_MOTION, table, "1.4", model.names("x"))
    for row, expected in HAND.items():
        assert sp.expand(parsed[row] - expected) == 0, (row, parsed[row])
    assert parsed[:3, 0] == sp.Matrix([q.v1, q.v2, q.v3])


def test_matrices_parse_as_printed(table):
    R = parse_matrix(notes.R01, table, "R01")
    assert sp.expand(R[0, 1] - (c1 * s2 * s3 - s1 * c3)) == 0
    assert R[2, 0] == -s2
    W = parse_matrix(notes.W, table, "W")
    assert list(W[2, :]) == [-q.k_m, q.k_m, -q.k_m, q.k_m]
    assert list(W[0, :]) == [0, -q.l * q.k_f, 0, q.l * q.k_f]
    A = parse_matrix(notes.A, table, "A")
    assert (A[3, 7], A[4, 8], A[6, 11], A[8, 9]) == (-q.g, q.g, 1, 1)
    assert sum(1 for a in A if a != 0) == 8
    B = parse_matrix(notes.B, table, "B")
    assert (B[5, 3], B[9, 0], B[10, 1], B[11, 2]) == (-1 / q.m, 1 / q.J1, 1 / q.J2, 1 / q.J3)


def test_linear_equations_read_delta_as_deviation(model):
    parsed = notes.parse_equations(notes.LINEAR_EQUATIONS, notes.linear_symbols(model), "1.5", model.names("x"))
    d = {s.name: sp.Symbol(f"delta_{s.name}", real=True) for s in list(q.X) + list(q.U)}
    assert parsed[3] == -q.g * d["theta2"]
    assert parsed[5] == -d["u4"] / q.m
    assert parsed[6] == d["w3"]


def test_left_sides_must_follow_the_state_order(model, table):
    swapped = notes.EQUATIONS_OF_MOTION.replace(r"\dot{q}_1", r"\dot{q}_9", 1)
    with pytest.raises(ValueError, match="state order"):
        notes.parse_equations(swapped, table, "1.4", model.names("x"))


def test_reading_ahead_parses_every_piece_the_claims_read(model, tmp_path, monkeypatch):
    """The pieces `latex_pieces` lists, parsed in a second process into an empty cache, are all
    that `claims` parses: afterwards it calls the parser not once, and gets the same claims."""
    import quadgen.latex as latex
    import sympy.parsing.latex as sympy_latex

    expected = notes.claims(model)
    monkeypatch.setattr(latex, "CACHE", tmp_path / "parses.json")
    latex._disk.cache_clear()
    latex._parse_cached.cache_clear()
    wait = latex.read_ahead(notes.latex_pieces())
    wait()
    assert (tmp_path / "parses.json").exists()  # written by the other process
    calls = []
    monkeypatch.setattr(sympy_latex, "parse_latex", lambda *args, **kwargs: calls.append(args))
    try:
        claims = notes.claims(model)
    finally:
        latex._disk.cache_clear()
        latex._parse_cached.cache_clear()
    assert calls == []
    assert [(c.key, c.published) for c in claims] == [(c.key, c.published) for c in expected]


def test_the_two_stage_parse_is_sympys_parse():
    """ANTLR's SLL prediction either gives LL's parse or fails (then LL runs): on every piece of
    the notes the result is SymPy's own parse, term for term, and SymPy's parser is left as it was."""
    from sympy.parsing.latex import _parse_latex_antlr, parse_latex

    import quadgen.latex as latex

    parser = _parse_latex_antlr.LaTeXParser
    for piece in dict.fromkeys(latex._CALL_PITFALL.sub(r"\1 \\cdot (", p.strip()) for p in notes.latex_pieces()):
        assert sp.srepr(latex.parse_two_stage(piece)) == sp.srepr(parse_latex(piece)), piece
    assert _parse_latex_antlr.LaTeXParser is parser
    with pytest.raises(Exception, match="I expected something else here|don't understand"):
        latex.parse_two_stage(r"\frac{u_1")  # a real syntax error is still one, from the LL stage
    assert _parse_latex_antlr.LaTeXParser is parser
