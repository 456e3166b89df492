"""Crawling: the octagon-origami body bending between two legs (Eqs. 5-17, Fig. 6).

Why a room of its own: the crawl model has its own geometry (body arc, chord and leg
equivalents, Eqs. 12-14), its own dynamics (ground reactions and friction of toe and sole,
Eqs. 5-11 and 15-17) driven by one :class:`Actuation`, the forces of Fig. 6, and its own
design sweep, refinement and sweep experiment; it shares only the designs
(:mod:`ojax.design`), the root finder and the sweep runner with the rest of ojax.
"""

from ojax.crawl.dynamics import (
    ANCHORINGS,
    DEFAULT_ACTUATION,
    Actuation,
    CrawlCycle,
    CrawlObjectives,
    GroundReaction,
    actuation_profile,
    crawl_cycle,
    crawl_objectives,
    ground_reaction_forces,
)
from ojax.crawl.experiment import CrawlExperiment, crawl_experiment
from ojax.crawl.forces import FIG6_MUS, Fig6Forces, fig6_forces
from ojax.crawl.geometry import (
    REAR_READINGS,
    BodyState,
    HalfCycle,
    LegEquivalent,
    body_state,
    chord_length,
    crawl_envelope,
    half_cycle_displacement,
    leg_equivalent,
)
from ojax.crawl.refine import Refinement, refine_designs
from ojax.crawl.sweep import (
    SWEEP_HI,
    SWEEP_LO,
    CrawlSweep,
    best_designs,
    friction_finding,
    run_crawl_sweep,
)

__all__ = [
    "ANCHORINGS",
    "DEFAULT_ACTUATION",
    "FIG6_MUS",
    "REAR_READINGS",
    "SWEEP_HI",
    "SWEEP_LO",
    "Actuation",
    "BodyState",
    "CrawlCycle",
    "CrawlExperiment",
    "CrawlObjectives",
    "CrawlSweep",
    "Fig6Forces",
    "GroundReaction",
    "HalfCycle",
    "LegEquivalent",
    "Refinement",
    "actuation_profile",
    "best_designs",
    "body_state",
    "chord_length",
    "crawl_cycle",
    "crawl_envelope",
    "crawl_experiment",
    "crawl_objectives",
    "fig6_forces",
    "friction_finding",
    "ground_reaction_forces",
    "half_cycle_displacement",
    "leg_equivalent",
    "refine_designs",
    "run_crawl_sweep",
]
