"""The basic and utility behaviors a compound-behavior definition can name."""

from __future__ import annotations

from nerd_herd_ros.behaviors.aggregation import Aggregation
from nerd_herd_ros.behaviors.base import Behavior
from nerd_herd_ros.behaviors.dispersion import Dispersion
from nerd_herd_ros.behaviors.following import Following
from nerd_herd_ros.behaviors.homing import Homing
from nerd_herd_ros.behaviors.utility import AvoidDrops, DropPuck, PickupPuck, Resting
from nerd_herd_ros.behaviors.wander import Avoidance, AvoidEverythingElse, AvoidOtherAgents, SafeWandering, Wander

#: Name -> class of every behavior a definition may use as a leaf.
BEHAVIORS: dict[str, type[Behavior]] = {
    cls.name: cls
    for cls in (
        SafeWandering,
        AvoidOtherAgents,
        AvoidEverythingElse,
        Avoidance,
        Wander,
        Following,
        Dispersion,
        Aggregation,
        Homing,
        PickupPuck,
        DropPuck,
        Resting,
        AvoidDrops,
    )
}

#: The five basic behaviors of chapter 4.
BASIC: tuple[str, ...] = ("safe_wandering", "following", "dispersion", "aggregation", "homing")
