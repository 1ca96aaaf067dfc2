"""Writes runtime/integrate/src/dop853_tableau.rs: the coefficients of
Dormand and Prince's 8(5,3) method with its 7th-order dense output, as
published by Hairer, Norsett and Wanner (Solving ODEs I; the DOP853 code).
The numbers are read from SciPy's table of the same coefficients, so that
they are exactly the doubles other implementations use.

    pip install scipy && python3 runtime/integrate/tools/dop853_tableau.py
"""
import pathlib

import scipy.integrate._ivp.dop853_coefficients as c

out = pathlib.Path(__file__).resolve().parents[1] / "src" / "dop853_tableau.rs"


def row(v):
    return "[" + ", ".join(repr(float(x)) for x in v) + "]"


lines = [
    "//! The DOP853 tableau (Hairer, Norsett & Wanner): 12 stages for the step,",
    "//! a 13th (the FSAL derivative) for the 5th- and 3rd-order error estimates,",
    "//! and 3 more for the 7th-order dense output. Written by",
    "//! tools/dop853_tableau.py; do not edit.",
    "#![allow(clippy::excessive_precision, clippy::unreadable_literal)]",
    "",
    f"pub const C: [f64; 16] = {row(c.C)};",
    f"pub const B: [f64; 12] = {row(c.B)};",
    f"pub const E3: [f64; 13] = {row(c.E3)};",
    f"pub const E5: [f64; 13] = {row(c.E5)};",
    "pub const A: [[f64; 16]; 16] = [",
]
for r in c.A:
    lines.append(f"    {row(r)},")
lines.append("];")
lines.append("pub const D: [[f64; 16]; 4] = [")
for r in c.D:
    lines.append(f"    {row(r)},")
lines.append("];")
out.write_text("\n".join(lines) + "\n")
print(f"wrote {out}")
