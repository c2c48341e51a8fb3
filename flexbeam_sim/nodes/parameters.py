"""Parameter descriptors shared by the nodes: a description and its range."""
from __future__ import annotations

from rcl_interfaces.msg import FloatingPointRange
from rcl_interfaces.msg import IntegerRange
from rcl_interfaces.msg import ParameterDescriptor


def describe(text, *, floating=None, integer=None, read_only=False, constraints=''):
    d = ParameterDescriptor(description=text, read_only=read_only,
                            additional_constraints=constraints)
    if floating is not None:
        d.floating_point_range = [
            FloatingPointRange(from_value=floating[0], to_value=floating[1], step=0.0)]
    if integer is not None:
        d.integer_range = [IntegerRange(from_value=integer[0], to_value=integer[1], step=1)]
    return d
