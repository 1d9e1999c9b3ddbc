"""controller: what a robot's controller is doing, published by the controller itself.

``<prefix>/<robot>/ais/state``  ControllerState  on every change of antigen or selection

Not a device interface: the AIS main module (client/controller) publishes it so that a
viewer and a recording show why the robot did what it did. Antigens and behaviour types are
the paper's Table 1 codes (1-8, 1-6); sets count from 1 as the paper does.
"""

from __future__ import annotations

from pydantic import Field

from ais.proto.codec import register
from ais.proto.common import Message


@register("controller.state")
class ControllerState(Message):
    """The immune network's last decision and its statistics so far."""

    time_s: float = Field(ge=0, description="[s] trial time of the control step")
    controller: str = Field(description="'idiotypic' or 'rl'")
    antigen: int = Field(ge=1, le=8, description="Table 1 antigen presented this step")
    antigen_name: str = Field(description="e.g. 'obstacle_left'")
    antigenic_set: int | None = Field(None, ge=1, description="set with the highest affinity P for the antigen")
    chosen_set: int | None = Field(None, ge=1, description="set whose behaviour runs")
    behaviour_type: int | None = Field(None, ge=1, le=6, description="Table 1 behaviour type T of the running gene")
    idiotypic_difference: bool = Field(False, description="the network chose another set than the antigenic one")
    difference_rate: float = Field(ge=0, le=1, description="idiotypic difference rate e so far")
    selections: int = Field(ge=0, description="behaviour selections so far")
    collisions: int = Field(ge=0, description="onsets of antigens 6-8 so far")
    behaviour_name: str = Field("", description="Table 1 name of behaviour_type, e.g. 'track the target'")
    concentrations: list[float] = Field(
        default_factory=list, description="antibody concentration c per set for the presented antigen (eq. 6), after"
        " this selection's update; empty for the RL-only controller")
    stimulation: list[float] = Field(
        default_factory=list, description="stimulation alpha per set by the antigenic set (eq. 2); empty for RL-only")
    suppression: list[float] = Field(
        default_factory=list, description="suppression delta per set by the antigenic set (eq. 3); empty for RL-only")
