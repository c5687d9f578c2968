"""Simulated operators: they drive Glovebox-v0 through the master only, as a person would."""

from glovebox_env.operators.human_operator import HumanOperator
from glovebox_env.operators.persona import (
    HELD_OUT_PERSONAS,
    NAMED_PERSONAS,
    TRAINING_PERSONAS,
    Persona,
    sample_persona,
)

__all__ = ["HELD_OUT_PERSONAS", "NAMED_PERSONAS", "TRAINING_PERSONAS", "HumanOperator", "Persona", "sample_persona"]
