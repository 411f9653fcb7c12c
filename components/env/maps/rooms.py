"""Built-in rooms, stored as text-format files in ``components/env/maps/rooms/``.

Sizes are ``rows x cols`` tiles of 0.5 m; the map edge is the wall, and every free
tile of every built-in room is reachable from its start (also without corner cutting).

==================  =======  ====================================================
name                size     what it is
==================  =======  ====================================================
``empty5x5``        5x5      the paper's training room (Fig. 2), start (0, 0) east
``living20``        20x20    the paper's 10 m x 10 m living room (Fig. 11a)
``kitchen12x8``     12x8     kitchen: L-shaped counter, fridge, island, table
``bedroom10x14``    10x14    bedroom: double bed, wardrobe, desk, dresser
``office16x24``     16x24    open-plan office: desk blocks, meeting table
``apartment24x32``  24x32    four rooms with inner walls and 2-tile doors
``corridor4x30``    4x30     2 m x 15 m hallway
``lshaped14x18``    14x18    L-shaped living and dining room
==================  =======  ====================================================
"""

from __future__ import annotations

from functools import cache
from importlib import resources

from components.env.maps.errors import MapError
from components.env.maps.grid_map import GridMap
from components.env.maps.text_format import parse_text

#: Names accepted by :func:`load_room`.
BUILTIN_ROOMS: tuple[str, ...] = (
    "empty5x5",
    "living20",
    "kitchen12x8",
    "bedroom10x14",
    "office16x24",
    "apartment24x32",
    "corridor4x30",
    "lshaped14x18",
)

_PACKAGE = "components.env.maps"
_FOLDER = "rooms"


def room_text(name: str) -> str:
    """The text-format source of the built-in room ``name``.

    Raises:
        MapError: ``name`` is not a built-in room.
    """
    if not isinstance(name, str) or name not in BUILTIN_ROOMS:
        raise MapError(f"unknown room {name!r}; expected one of: {', '.join(BUILTIN_ROOMS)}")
    return resources.files(_PACKAGE).joinpath(_FOLDER).joinpath(f"{name}.txt").read_text(encoding="utf-8")


def load_room(name: str) -> GridMap:
    """The built-in room ``name`` (see :data:`BUILTIN_ROOMS`); maps are immutable and cached.

    Raises:
        MapError: ``name`` is not a built-in room.
    """
    if not isinstance(name, str) or name not in BUILTIN_ROOMS:
        raise MapError(f"unknown room {name!r}; expected one of: {', '.join(BUILTIN_ROOMS)}")
    return _load_room(name)


@cache
def _load_room(name: str) -> GridMap:
    return parse_text(room_text(name), name=name, source=f"<room {name}>")
