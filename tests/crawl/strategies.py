"""Hypothesis strategies shared by the crawl tests: random leg and body dimensions (SI)."""

import numpy as np
from hypothesis import strategies as st

import ojax

MM = 1e-3

#: Leg and body dimensions inside the sweep box's usual range (m).
designs = st.fixed_dictionaries(
    {
        "h_f": st.floats(8 * MM, 25 * MM),
        "H_f": st.floats(5 * MM, 20 * MM),
        "b_f": st.floats(4 * MM, 15 * MM),
        "r_f": st.floats(1 * MM, 6 * MM),
        "h_r": st.floats(8 * MM, 25 * MM),
        "H_r": st.floats(5 * MM, 20 * MM),
        "b_r": st.floats(4 * MM, 15 * MM),
        "r_r": st.floats(1 * MM, 6 * MM),
        "L": st.floats(70 * MM, 100 * MM),
    }
)


def to_design(d, dtype=np.float64):
    """A :class:`ojax.CrawlDesign` of the drawn dimensions (other fields default)."""
    return ojax.CrawlDesign(**{k: dtype(v) for k, v in d.items()})
