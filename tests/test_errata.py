"""Each erratum of derivation/errata.toml, demonstrated: the notes' text is wrong where the erratum
says, the correction is right, and the notes' final results hold nevertheless."""

import pytest
import sympy as sp

from derivation import notes
from derivation import quadrotor as q
from quadgen.latex import aligned_equations, parse, parse_matrix, rows
from quadgen.linearize import deviation

DEMONSTRATED = set()


def demonstrates(erratum_id):
    DEMONSTRATED.add(erratum_id)
    return lambda test: test


def test_every_erratum_is_demonstrated():
    assert DEMONSTRATED == {e["id"] for e in notes.errata()}


def test_errata_entries_are_complete():
    for e in notes.errata():
        assert set(e) == {"id", "kind", "where", "notes", "correct", "why"}, e["id"]
        assert e["kind"] in ("error", "label", "typesetting", "spelling", "omission")


@pytest.fixture(scope="module")
def table(model):
    return notes.symbols(model)


@demonstrates("thrust-sign")
def test_printed_rotor_force_is_the_magnitude_not_the_z_component(model, table):
    printed = parse(notes.right_side(notes.THRUST), table, "1.2")
    body_force = model.results["f_rotors_sigma"].expr
    assert sp.expand(body_force[2] + printed) == 0  # z component is minus the printed value
    assert sp.expand(model.results["thrust"].expr - printed) == 0  # which is the thrust u4


@demonstrates("u4-direction")
def test_u4_is_a_thrust_along_minus_body_z(model):
    assert model.results["f_rotors"].expr == sp.Matrix([0, 0, -q.u4])
    assert model.results["hover_input"].expr[3].is_positive


@demonstrates("sixteen-parameters")
def test_the_equations_have_sixteen_variables_and_five_parameters(model):
    assert len(model.groups["x"]) + len(model.groups["u"]) == 16
    used_parameters = model.f.free_symbols & set(model.symbols("p"))
    assert used_parameters == {q.m, q.g, q.J1, q.J2, q.J3}
    assert {q.l, q.k_f, q.k_m} <= model.results["W"].expr.free_symbols


def linearization_example(model):
    """The notes' second line of the worked example, read with x̄ nominal and δx deviations."""
    table = notes.symbols(model)
    for v in list(q.STATES):
        table[v.name + "bar"] = v.symbol
        table[v.name] = deviation(v.symbol)
    for i, angle in enumerate((q.theta1, q.theta2, q.theta3), 1):
        table[f"c{i}bar"], table[f"s{i}bar"] = sp.cos(angle), sp.sin(angle)
    table["delta"] = sp.Integer(1)
    second_line = aligned_equations(notes.LINEARIZATION_EXAMPLE)[1][1]
    return parse(second_line, table, "1.5 example"), table


def taylor_of_theta2_dot(model):
    f8 = model.f[7]
    return f8 + sum(sp.diff(f8, s) * deviation(s) for s in q.X)


@demonstrates("example-wrong-term")
@demonstrates("example-wrong-sign")
def test_worked_example_is_wrong_off_hover_and_right_at_hover(model):
    printed, table = linearization_example(model)
    true = taylor_of_theta2_dot(model)
    d = {s: deviation(s) for s in q.X}
    # The printed expansion misses exactly the two terms the errata name...
    error = sp.expand(printed - true)
    assert error == sp.expand(sp.cos(q.theta3) * q.w3 * (d[q.theta2] + d[q.theta3]) + 2 * sp.sin(q.theta3) * d[q.w3])
    # ...the corrected terms make it the Taylor expansion...
    corrected = (printed - sp.cos(q.theta3) * q.w3 * d[q.theta2] - sp.cos(q.theta3) * q.w3 * d[q.theta3]
                 - 2 * sp.sin(q.theta3) * d[q.w3])
    assert sp.expand(corrected - true) == 0
    # ...and at hover both give the notes' result δθ̇2 = δw2.
    hover = q.hover_state()
    assert sp.expand(printed.xreplace(hover)) == d[q.w2] == sp.expand(true.xreplace(hover))


@demonstrates("delta-x-label")
def test_delta_x_is_the_state_deviation_not_its_derivative(model, claims):
    table = notes.symbols(model)
    A = parse_matrix(notes.A, table, "A")
    B = parse_matrix(notes.B, table, "B")
    du = sp.Matrix([deviation(s) for s in q.U])
    linear = next(c.published for c in claims if c.key == "linear")
    as_state = A * sp.Matrix([deviation(s) for s in q.X]) + B * du
    assert as_state == linear
    derivative = sp.Matrix([sp.Symbol(f"dot_delta_{s.name}") for s in q.X])
    as_printed = A * derivative + B * du
    assert as_printed[0] == derivative[3] != linear[0]  # "δq̇1 = δv̇1", not δv1
    assert len(rows(notes.DELTA_X.split("bmatrix")[1])) == 12


@demonstrates("hover-yaw")
def test_hover_holds_at_any_yaw_where_the_printed_A_does_not(model, claims):
    A_level = next(c.published for c in claims if c.key == "A_hover")
    A_yaw = model.results["A_hover_yaw"].expr
    assert A_yaw.xreplace({q.theta1: 0}) == A_level
    assert A_yaw.xreplace({q.theta1: sp.pi / 2}) != A_level


@demonstrates("W-extra-column")
def test_W_typo_has_a_fifth_empty_cell():
    third_row = rows(notes.W.split("bmatrix}")[1])[2]
    assert third_row.split("&")[-1].strip() == "" and len(third_row.split("&")) == 5


@demonstrates("inverse-not-shown")
def test_the_inverse_is_not_among_the_notes_latex_and_the_derivation_gives_it(model):
    printed = [value for name, value in vars(notes).items() if name.isupper() and isinstance(value, str)]
    assert not any("W^{-1}" in text or "W^-1" in text for text in printed)
    W, W_inv = model.results["W"].expr, model.results["W_inv"].expr
    assert (W * W_inv).applyfunc(sp.simplify) == sp.eye(4)


@demonstrates("example-left-side")
def test_the_worked_example_expands_about_the_nominal_theta2():
    left = aligned_equations(notes.LINEARIZATION_EXAMPLE)[1][0]
    assert r"{\theta_2} + \delta\theta" in left and r"\overline" not in left and r"\delta\theta_2" not in left


@demonstrates("chapter-number")
def test_sections_are_cited_as_printed(model):
    assert {r.section for r in model.results.values()} <= {"1.2", "1.3", "1.4", "1.5"}


@demonstrates("picture-missing")
def test_the_rotor_layout_follows_from_the_torques_of_1_2(model, table):
    """τx = −Σ yᵢ k_f σᵢ² and τy = Σ xᵢ k_f σᵢ² (thrust along −z at (xᵢ, yᵢ, 0)): each rotor's
    position read off the notes' formulas is the derivation's; τz's signs are the spins."""
    tau_x, tau_y, tau_z = (parse(notes.right_side(text), table, "1.2") for text in (notes.TAU_X, notes.TAU_Y, notes.TAU_Z))
    rotors = model.airframe.rotors
    for i, (rotor, s) in enumerate(zip(rotors, model.symbols("sigma"))):
        position, spin = q.rotor_position(rotor), rotor.spin
        coefficient = lambda expr: sp.expand(expr).coeff(s**2)  # noqa: E731
        read = sp.Matrix([coefficient(tau_y) / q.k_f, -coefficient(tau_x) / q.k_f, 0])
        assert read == position, f"rotor {i + 1}"
        assert coefficient(tau_z) == -spin * q.k_m  # clockwise from above (+1): reaction −k_m σ²


@demonstrates("S-and-w-hat-not-printed")
def test_S_and_w_hat_are_read_off_the_scalar_equations(model, claims):
    published = next(c.published for c in claims if c.key == "f")
    w = sp.Matrix([q.w1, q.w2, q.w3])
    S_read = published[6:9, 0].jacobian(w).applyfunc(sp.simplify)
    assert (S_read - model.results["S"].expr).applyfunc(sp.simplify) == sp.zeros(3, 3)
    J = sp.diag(q.J1, q.J2, q.J3)
    w_hat = sp.Matrix([[0, -q.w3, q.w2], [q.w3, 0, -q.w1], [-q.w2, q.w1, 0]])
    torque = sp.Matrix(q.U[:3])
    assert (published[9:12, 0] - J.inv() * (torque - w_hat * J * w)).applyfunc(sp.simplify) == sp.zeros(3, 1)


@demonstrates("small-deviations")
def test_the_linear_model_needs_small_deviations_not_small_values(model):
    """About hover at yaw 2 rad and u4 = mg (values that are not small), the error of the linear
    model shrinks like the square of the deviation: halving the deviation quarters it."""
    values = {q.m: 0.5, q.g: 9.81, q.l: 0.2, q.k_f: 1e-5, q.k_m: 2e-7, q.J1: 0.01, q.J2: 0.012, q.J3: 0.02}
    nominal_x = {**dict.fromkeys(q.X, 0), q.q1: 3.0, q.q3: -5.0, q.theta1: 2.0}
    nominal_u = {**dict.fromkeys(q.U, 0), q.u4: values[q.m] * values[q.g]}
    A = model.results["A_hover_yaw"].expr.xreplace({**values, q.theta1: 2.0})
    B = model.results["B_hover"].expr.xreplace(values)
    direction_x = sp.Matrix([0.1, -0.2, 0.3, 0.2, 0.1, -0.1, 0.3, 0.2, -0.25, 0.4, -0.3, 0.2])
    direction_u = sp.Matrix([1e-3, -2e-3, 5e-4, 0.5])

    def linearization_error(scale):
        point = {s: nominal_x[s] + scale * d for s, d in zip(q.X, direction_x)}
        point.update({s: nominal_u[s] + scale * d for s, d in zip(q.U, direction_u)})
        exact = model.f.xreplace({**values, **point}).evalf(30)
        linear = scale * (A * direction_x + B * direction_u)
        return max(abs(e - a) for e, a in zip(exact, linear))

    big, half = linearization_error(0.02), linearization_error(0.01)
    assert 3.5 < big / half < 4.5


def test_spelling_errata_change_one_word_each():
    for e in notes.errata():
        if e["kind"] == "spelling":
            wrong, right = e["notes"].split(), e["correct"].split()
            assert len(wrong) == len(right) and sum(a != b for a, b in zip(wrong, right)) == 1, e["id"]
            misspelt = next(a for a, b in zip(wrong, right) if a != b)
            assert e["id"] == f"spelling-{misspelt}"


for _erratum in notes.errata():
    if _erratum["kind"] == "spelling":
        DEMONSTRATED.add(_erratum["id"])  # by test_spelling_errata_change_one_word_each
