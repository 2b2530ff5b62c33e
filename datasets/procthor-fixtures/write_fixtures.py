#!/usr/bin/env python3
"""Writes the ProcTHOR-schema test houses of this directory.

Every house here is the project's own: room layouts, doors, windows and object
placements were chosen by hand for the tests (nothing is copied from a public
house). They follow ProcTHOR's house schema "1.0.0" (see docs/procthor.md):
one wall face per room side (running clockwise seen from above, as ProcTHOR
writes them), `wall|exterior|...` faces in some houses, door/window holes in
wall0-local coordinates, objects with world bounding-box centres and Unity
Euler rotations, children nested under the object they stand on.

The assetIds are real ones (they exist in the asset database of the PyPI
package procthor==0.0.1.dev2). `test-asset-database.json` lists the same
assetIds with sizes WE chose (round numbers by type, not ProcTHOR's); the Rust
tests use it, the Python test uses the real database.

Run from anywhere: python3 datasets/procthor-fixtures/write_fixtures.py
"""

import copy
import gzip
import io
import json
import math
import os

HERE = os.path.dirname(os.path.abspath(__file__))


def v(x, y, z):
    return {"x": x, "y": y, "z": z}


def fmt(a):
    return f"{a:.2f}"


class HouseBuilder:
    def __init__(self, spec_id, height):
        self.height = height
        self.spec_id = spec_id
        self.rooms = []
        self.walls = []
        self.doors = []
        self.windows = []
        self.objects = []

    def room(self, num, room_type, corners):
        """corners: plan points (x, z) counter-clockwise seen from above."""
        self.rooms.append({
            "id": f"room|{num}",
            "roomType": room_type,
            "floorPolygon": [v(x, 0, z) for x, z in corners],
            "floorMaterial": {"name": "OakWoodFloor"},
            "ceilings": [],
            "children": [],
        })
        # ProcTHOR's room faces run clockwise seen from above
        cw = list(reversed(corners))
        faces = []
        for i in range(len(cw)):
            a, b = cw[i], cw[(i + 1) % len(cw)]
            faces.append(self._face(f"room|{num}", str(num), a, b))
        return faces

    def _face(self, room_id, tag, a, b, top_first=False):
        lo = min(a, b)
        hi = max(a, b)
        wid = f"wall|{tag}|{fmt(lo[0])}|{fmt(lo[1])}|{fmt(hi[0])}|{fmt(hi[1])}"
        h = self.height
        bottom = [v(a[0], 0, a[1]), v(b[0], 0, b[1])]
        top = [v(a[0], h, a[1]), v(b[0], h, b[1])]
        self.walls.append({
            "id": wid,
            "roomId": room_id,
            # ProcTHOR lists room faces bottom edge first, exterior faces top edge first
            "polygon": top + bottom if top_first else bottom + top,
            "material": {"name": "BrownDrywall" if top_first else "PureWhite"},
        })
        return wid

    def exterior_of(self, face_id):
        """The outside face of an exterior wall: the room's face run backwards."""
        p = next(w["polygon"] for w in self.walls if w["id"] == face_id)
        a, b = (p[0]["x"], p[0]["z"]), (p[1]["x"], p[1]["z"])
        return self._face("exterior", "exterior", b, a, top_first=True)

    def door(self, did, asset, room0, room1, wall0, wall1, x0, x1, top):
        self.doors.append({
            "id": did, "assetId": asset, "room0": room0, "room1": room1,
            "wall0": wall0, "wall1": wall1,
            "holePolygon": [v(x0, 0, 0), v(x1, top, 0)],
            "assetPosition": v((x0 + x1) / 2, top / 2, 0),
            "openable": True, "openness": 1,
        })

    def window(self, wid, asset, room, wall0, wall1, x0, x1, y0, y1):
        self.windows.append({
            "id": wid, "assetId": asset, "room0": room, "room1": room,
            "wall0": wall0, "wall1": wall1,
            "holePolygon": [v(x0, y0, 0), v(x1, y1, 0)],
            "assetPosition": v((x0 + x1) / 2, (y0 + y1) / 2, 0),
        })

    def house(self):
        return {
            "doors": self.doors,
            "metadata": {
                "agent": {"horizon": 30, "position": v(1.0, 0.95, 1.0),
                          "rotation": v(0, 90, 0), "standing": True},
                "roomSpecId": self.spec_id,
                "schema": "1.0.0",
                "warnings": {},
            },
            "objects": self.objects,
            "proceduralParameters": {
                "ceilingMaterial": {"name": "PureWhite"},
                "floorColliderThickness": 1.0,
                "lights": [],
                "receptacleHeight": 0.7,
                "reflections": [],
                "skyboxId": "Sky1",
            },
            "rooms": self.rooms,
            "walls": self.walls,
            "windows": self.windows,
        }


def obj(oid, asset, pos, rot=(0, 0, 0), children=(), kinematic=True, **extra):
    o = {
        "assetId": asset,
        "id": oid,
        "kinematic": kinematic,
        "position": v(*pos),
        "rotation": v(*rot),
        "layer": "Procedural0",
        "material": None,
    }
    if children:
        o["children"] = list(children)
    o.update(extra)
    return o


def rect_room():
    """One 4 x 3 m living room; numeric ids ("1|0|0"); an exterior door whose
    exterior face is left out of walls[], as some ProcTHOR houses do."""
    h = HouseBuilder("living-room", 2.5)
    # faces of a rectangle (x0,z0)-(x1,z1), clockwise from above:
    # north (x0,z1)->(x1,z1), east (x1,z1)->(x1,z0), south (x1,z0)->(x0,z0), west (x0,z0)->(x0,z1)
    w_north, w_east, w_south, w_west = h.room(1, "LivingRoom", [(0, 0), (4, 0), (4, 3), (0, 3)])
    h.window("window|1|0", "Window_Hung_36x32", "room|1", w_north, "wall|exterior|0.00|3.00|4.00|3.00",
             1.52, 2.48, 0.85, 1.76)
    h.door("door|1|0", "Doorway_2", "room|1", "room|1", w_south, "wall|exterior|0.00|0.00|4.00|0.00",
           1.0, 2.0, 2.07)
    h.objects = [
        # long side (Unity x) turned by 90 degrees: runs along the plan's y
        obj("1|0|0", "RoboTHOR_sofa_alrid", (0.6, 0.41, 1.5), (0, 90, 0)),
        obj("1|1|0", "TV_Stand_201_1", (3.6, 0.36, 1.5), (0, 270, 0), children=[
            obj("1|1|1", "Television_1", (3.6, 1.1, 1.5), (0, 270, 0), kinematic=False),
        ]),
        obj("1|2|0", "Houseplant_1", (3.5, 0.3, 2.5), kinematic=False),
        obj("1|3|0", "Coffee_Table_202_1", (2.0, 0.22, 1.5), (0, 90, 0), children=[
            obj("1|3|1", "Vase_Decorative_1", (2.0, 0.59, 1.4), kinematic=False),
        ]),
    ]
    return h.house()


def l_room():
    """An L-shaped bedroom; typed ids ("Bed|2|0"), a chair at 37 degrees, a
    baseball bat lying on the floor (rotation z = 90), one object with an
    explicit objectType, an exterior door with its exterior face present."""
    h = HouseBuilder("bedroom", 2.7)
    corners = [(0, 0), (6, 0), (6, 2.5), (2.5, 2.5), (2.5, 5), (0, 5)]
    faces = h.room(2, "Bedroom", corners)
    # faces run clockwise: (0,5)->(2.5,5), (2.5,5)->(2.5,2.5), (2.5,2.5)->(6,2.5), (6,2.5)->(6,0), (6,0)->(0,0), (0,0)->(0,5)
    w_notch, w_east = faces[2], faces[3]
    ext_east = h.exterior_of(w_east)
    h.door("door|2|0", "Doorframe_2", "room|2", "room|2", w_east, ext_east, 0.5, 1.5, 2.07)
    h.window("window|2|0", "Window_Fixed_36x48", "room|2", w_notch, "wall|exterior|2.50|2.50|6.00|2.50",
             1.04, 1.96, 0.9, 2.12)
    h.objects = [
        obj("Bed|2|0", "Bed_1", (1.2, 0.455, 1.0), (0, 90, 0)),
        obj("SideTable|2|1", "RoboTHOR_side_table_hol", (2.6, 0.25, 0.4), children=[
            obj("AlarmClock|surface|2|2", "Alarm_Clock_1", (2.6, 0.61, 0.4), (0, 180, 0), kinematic=False),
        ]),
        obj("Chair|2|3", "Chair_002_1", (1.0, 0.48, 3.6), (0, 37, 0), kinematic=False),
        obj("BaseballBat|2|4", "BaseballBat_1", (3.7, 0.04, 0.6), (0, 30, 90), kinematic=False),
        obj("BasketBall|2|5", "Basketball_1", (3.0, 0.12, 1.7), kinematic=False),
        obj("Desk|2|6", "Desk_229_1", (1.0, 0.375, 4.6), (0, 180, 0), children=[
            obj("Laptop|surface|2|7", "Laptop_1", (1.0, 0.89, 4.6), (0, 180, 0), kinematic=False),
        ]),
        # Objaverse-era houses name the type explicitly; it wins over the asset's
        obj("2|8|0", "Chair_002_2", (1.9, 0.61, 4.0), (0, 270, 0), kinematic=False, objectType="ArmChair"),
    ]
    return h.house()


def four_rooms():
    """Kitchen | living room on the south side, bathroom | bedroom on the north
    side (x right, z up seen from above); three interior doors, one exterior
    door, two windows, exterior faces for every outside wall, all 16 ProcTHOR
    ObjectNav target types, children nested two deep."""
    h = HouseBuilder("4-room", 2.8)
    k = h.room(2, "Kitchen", [(0, 0), (4, 0), (4, 4), (0, 4)])
    lv = h.room(3, "LivingRoom", [(4, 0), (9, 0), (9, 4), (4, 4)])
    ba = h.room(4, "Bathroom", [(0, 4), (4, 4), (4, 7), (0, 7)])
    be = h.room(5, "Bedroom", [(4, 4), (9, 4), (9, 7), (4, 7)])
    # faces of each rectangle, clockwise from above: north (+x), east (-z), south (-x), west (+z)
    k_north, k_east, k_south, k_west = k
    l_north, l_east, l_south, l_west = lv
    b_north, b_east, b_south, b_west = ba
    e_north, e_east, e_south, e_west = be
    ext = {f: h.exterior_of(f) for f in [k_west, k_south, l_south, l_east, b_west, b_north, e_north, e_east]}
    # kitchen <-> living: kitchen's east face runs (4,4)->(4,0); hole 1..2 m from (4,4) is z 3..2
    h.door("door|2|3", "Doorway_2", "room|2", "room|3", k_east, l_west, 1.0, 2.0, 2.07)
    # living <-> bedroom, named from the bedroom: its south face runs (9,4)->(4,4); x 8..7
    h.door("door|3|5", "Doorway_2", "room|5", "room|3", e_south, l_north, 1.0, 2.0, 2.07)
    # bathroom <-> bedroom: bathroom's east face runs (4,7)->(4,4); hole 0.8..1.6 is z 6.2..5.4
    h.door("door|4|5", "Doorframe_2", "room|4", "room|5", b_east, e_west, 0.8, 1.6, 2.07)
    # exterior door: living room's south face runs (9,0)->(4,0); hole 2..3 is x 7..6
    h.door("door|0|3", "Doorway_Double_1", "room|3", "room|3", l_south, ext[l_south], 2.0, 3.0, 2.13)
    # kitchen west window: face (0,0)->(0,4), z 1.5..2.5
    h.window("window|2|0", "Window_Hung_36x32", "room|2", k_west, ext[k_west], 1.5, 2.46, 0.9, 1.81)
    # bedroom north window: face (4,7)->(9,7), x 6.0..7.53
    h.window("window|5|0", "Window_Fixed_60x48", "room|5", e_north, ext[e_north], 2.0, 3.53, 0.9, 2.12)
    h.objects = [
        # kitchen
        obj("CounterTop|2|0", "Countertop_I_6x2", (2.0, 0.47, 0.35), children=[
            obj("Mug|surface|2|1", "Mug_1", (1.6, 0.99, 0.35), kinematic=False),
            obj("SprayBottle|surface|2|2", "Spray_Bottle_1", (2.5, 1.06, 0.3), (0, 180, 0), kinematic=False),
        ]),
        obj("Fridge|2|3", "Fridge_1", (0.45, 0.98, 3.4), (0, 90, 0), children=[
            obj("Apple|surface|2|4", "Apple_1", (0.45, 1.2, 3.4), kinematic=False),
        ]),
        obj("GarbageCan|2|5", "bin_1", (3.6, 0.25, 0.45), kinematic=False),
        obj("DiningTable|2|6", "Dining_Table_205_1", (2.2, 0.37, 2.4), children=[
            obj("Bowl|surface|2|7", "Bowl_1", (2.2, 0.78, 2.4), kinematic=False, children=[
                obj("Apple|surface|2|8", "Apple_10", (2.2, 0.82, 2.4), kinematic=False),
            ]),
        ]),
        obj("Chair|2|9", "Chair_002_1", (2.2, 0.48, 1.55), kinematic=False),
        obj("Chair|2|10", "Chair_002_3", (1.35, 0.48, 2.6), (0, 90, 0), kinematic=False),
        # living room
        obj("Sofa|3|0", "RoboTHOR_sofa_ektorp_v", (5.6, 0.45, 3.4), (0, 180, 0)),
        obj("TVStand|3|1", "TV_Stand_201_1", (5.6, 0.36, 1.2), children=[
            obj("Television|surface|3|2", "Television_1", (5.6, 1.1, 1.2), kinematic=False),
        ]),
        obj("HousePlant|3|3", "Houseplant_1", (8.5, 0.3, 0.5), kinematic=False),
        obj("ArmChair|3|4", "Armchair_201_3", (8.3, 0.35, 2.0), (0, 270, 0)),
        obj("SideTable|3|5", "RoboTHOR_side_table_hol", (8.5, 0.25, 3.5), children=[
            obj("Vase|surface|3|6", "Vase_Decorative_1", (8.5, 0.64, 3.5), kinematic=False),
        ]),
        # bathroom
        obj("Toilet|4|0", "Toilet_1", (0.5, 0.52, 6.0), (0, 90, 0)),
        obj("Sink|4|1", "Sink_1", (2.0, 0.52, 6.6), (0, 180, 0)),
        obj("GarbageCan|4|2", "RoboTHOR_garbage_bin_ai2_1_v", (3.0, 0.19, 6.7), kinematic=False),
        # bedroom
        obj("Bed|5|0", "Bed_1", (6.0, 0.455, 5.9), (0, 180, 0)),
        obj("SideTable|5|1", "RoboTHOR_side_table_hol", (7.1, 0.25, 6.6), children=[
            obj("AlarmClock|surface|5|2", "Alarm_Clock_1", (7.1, 0.61, 6.6), kinematic=False),
        ]),
        obj("Desk|5|3", "Desk_229_1", (8.6, 0.375, 5.6), (0, 270, 0), children=[
            obj("Laptop|surface|5|4", "Laptop_1", (8.6, 0.89, 5.6), (0, 270, 0), kinematic=False),
        ]),
        obj("Chair|5|5", "Chair_002_1", (7.9, 0.48, 5.6), (0, 75, 0), kinematic=False),
        obj("BaseballBat|5|6", "BaseballBat_1", (8.3, 0.04, 6.6), (0, 45, 90), kinematic=False),
        obj("BasketBall|5|7", "Basketball_1", (4.5, 0.12, 4.5), kinematic=False),
    ]
    return h.house()


def l_corner(turn):
    """Issue 13's leak pattern: a 5 x 5 m bedroom whose walls meet in an L
    at (5, 5), a living room wrapped round the outside of that corner (x 5..8
    or z 5..8), a hallway below both (z -3..0) with a door to each. The bed
    stands 2.5 cm from the inside of the corner (ProcTHOR puts furniture
    against wall faces that have no thickness; our 0.1 m walls overlap its
    footprint by 2.5 cm), turned `turn` degrees."""
    h = HouseBuilder("l-corner", 2.6)
    a_north, a_east, a_south, a_west = h.room(2, "Bedroom", [(0, 0), (5, 0), (5, 5), (0, 5)])
    c = h.room(3, "LivingRoom", [(5, 0), (8, 0), (8, 8), (0, 8), (0, 5), (5, 5)])
    # the hallway's top side is split where the bedroom and living room meet
    b = h.room(4, "Hallway", [(0, -3), (8, -3), (8, 0), (5, 0), (0, 0)])
    c_south = c[4]  # (8, 0) -> (5, 0)
    b_to_a, b_to_c = b[0], b[1]  # (0, 0) -> (5, 0), (5, 0) -> (8, 0)
    # bedroom's south face runs (5, 0) -> (0, 0): hole 3.5..4.4 is x 1.5..0.6
    h.door("door|2|4", "Doorway_2", "room|2", "room|4", a_south, b_to_a, 3.5, 4.4, 2.07)
    # living room's south face runs (8, 0) -> (5, 0): hole 0.5..1.4 is x 7.5..6.6
    h.door("door|3|4", "Doorway_2", "room|3", "room|4", c_south, b_to_c, 0.5, 1.4, 2.07)
    w, d = TEST_SIZES["Bed"][0], TEST_SIZES["Bed"][2]
    # Unity's rotation.y turns clockwise seen from above
    t = math.radians(turn)
    ex = abs(w / 2 * math.cos(t)) + abs(d / 2 * math.sin(t))
    ez = abs(w / 2 * math.sin(t)) + abs(d / 2 * math.cos(t))
    tuck = 5 - 0.025
    h.objects = [
        obj("Bed|2|0", "Bed_1", (round(tuck - ex, 4), 0.455, round(tuck - ez, 4)), (0, turn, 0)),
        obj("Sofa|3|0", "RoboTHOR_sofa_ektorp_v", (6.5, 0.45, 7.45), (0, 180, 0)),
    ]
    return h.house()


# Sizes for test-asset-database.json: ours, by type (x width, y height, z depth).
TEST_SIZES = {
    "Sofa": (2.0, 0.9, 0.9), "TVStand": (1.2, 0.6, 0.45), "Television": (1.1, 0.7, 0.2),
    "HousePlant": (0.5, 0.8, 0.5), "CoffeeTable": (1.0, 0.45, 0.6), "Vase": (0.15, 0.3, 0.15),
    "Bed": (1.6, 0.9, 2.1), "SideTable": (0.5, 0.5, 0.5), "AlarmClock": (0.16, 0.2, 0.08),
    "Chair": (0.5, 0.95, 0.55), "BaseballBat": (0.08, 0.96, 0.1), "BasketBall": (0.24, 0.24, 0.24),
    "Desk": (1.2, 0.75, 0.6), "Laptop": (0.35, 0.28, 0.27), "Fridge": (0.9, 1.9, 0.75),
    "Apple": (0.1, 0.1, 0.1), "GarbageCan": (0.4, 0.5, 0.35), "DiningTable": (1.5, 0.75, 0.9),
    "Bowl": (0.18, 0.08, 0.18), "Mug": (0.12, 0.1, 0.1), "SprayBottle": (0.06, 0.25, 0.1),
    "CounterTop": (1.8, 0.9, 0.6), "ArmChair": (1.0, 0.9, 0.9), "Toilet": (0.55, 1.0, 0.9),
    "Sink": (0.7, 1.0, 0.6), "Doorway": (1.0, 2.1, 0.2), "Doorframe": (1.0, 2.1, 0.1),
    "Window": (1.0, 1.0, 0.1),
}

# assetId -> objectType for every asset the houses name (the real types).
ASSET_TYPES = {
    "RoboTHOR_sofa_alrid": "Sofa", "RoboTHOR_sofa_ektorp_v": "Sofa", "TV_Stand_201_1": "TVStand",
    "Television_1": "Television", "Houseplant_1": "HousePlant", "Coffee_Table_202_1": "CoffeeTable",
    "Vase_Decorative_1": "Vase", "Bed_1": "Bed", "RoboTHOR_side_table_hol": "SideTable",
    "Alarm_Clock_1": "AlarmClock", "Chair_002_1": "Chair", "Chair_002_2": "Chair",
    "Chair_002_3": "Chair", "BaseballBat_1": "BaseballBat", "Basketball_1": "BasketBall",
    "Desk_229_1": "Desk", "Laptop_1": "Laptop", "Fridge_1": "Fridge", "Apple_1": "Apple",
    "Apple_10": "Apple", "bin_1": "GarbageCan", "RoboTHOR_garbage_bin_ai2_1_v": "GarbageCan",
    "Dining_Table_205_1": "DiningTable", "Bowl_1": "Bowl", "Mug_1": "Mug",
    "Spray_Bottle_1": "SprayBottle", "Countertop_I_6x2": "CounterTop", "Armchair_201_3": "ArmChair",
    "Toilet_1": "Toilet", "Sink_1": "Sink", "Doorway_2": "Doorway", "Doorway_Double_1": "Doorway",
    "Doorframe_2": "Doorframe", "Window_Hung_36x32": "Window", "Window_Fixed_36x48": "Window",
    "Window_Fixed_60x48": "Window",
}


def lowest_centres(houses):
    """assetId -> the lowest centre height (position.y) it is placed at."""
    low = {}

    def visit(o):
        tilted = o["rotation"]["x"] != 0 or o["rotation"]["z"] != 0
        if not tilted:  # a tilted asset's height is not its y extent
            low[o["assetId"]] = min(low.get(o["assetId"], 1e9), o["position"]["y"])
        for c in o.get("children", []):
            visit(c)

    for h in houses:
        for o in h["objects"]:
            visit(o)
    return low


def test_asset_db(houses):
    """Our sizes by type; an asset's height is capped at twice the lowest
    centre it is placed at, so every fixture object stands on or above the floor."""
    low = lowest_centres(houses)
    db = {}
    for asset_id, t in sorted(ASSET_TYPES.items()):
        x, y, z = TEST_SIZES[t]
        if asset_id in low:
            y = min(y, round(2 * low[asset_id], 3))
        db.setdefault(t, []).append({
            "assetId": asset_id,
            "boundingBox": {"x": x, "y": y, "z": z},
            "objectType": t,
            "primaryProperty": "Static",
            "secondaryProperties": [],
            "split": "train",
        })
    return db


def broken(house, edit):
    h = copy.deepcopy(house)
    edit(h)
    return h


def write_json(name, data):
    with open(os.path.join(HERE, name), "w") as f:
        json.dump(data, f, indent=2)
        f.write("\n")


def write_jsonl_gz(name, lines):
    buf = io.BytesIO()
    # mtime=0 keeps the file byte-identical between runs
    with gzip.GzipFile(fileobj=buf, mode="wb", mtime=0, filename="") as gz:
        for line in lines:
            gz.write((line if isinstance(line, str) else json.dumps(line, separators=(",", ":"))).encode())
            gz.write(b"\n")
    with open(os.path.join(HERE, name), "wb") as f:
        f.write(buf.getvalue())


def main():
    rect, l_shape, four = rect_room(), l_room(), four_rooms()
    write_json("rect_room.json", rect)
    write_json("l_room.json", l_shape)
    write_json("four_rooms.json", four)
    write_jsonl_gz("houses.jsonl.gz", [rect, l_shape, four])
    corner, corner_turned = l_corner(0), l_corner(20)
    write_json("l_corner.json", corner)
    write_json("l_corner_turned.json", corner_turned)
    write_json("test-asset-database.json", test_asset_db([rect, l_shape, four, corner, corner_turned]))

    def no_child_position(h):
        del h["objects"][1]["children"][0]["position"]

    def unknown_asset(h):
        h["objects"][2]["assetId"] = "Houseplant_999"

    def two_vertex_room(h):
        h["rooms"][0]["floorPolygon"] = h["rooms"][0]["floorPolygon"][:2]

    def unknown_wall(h):
        h["doors"][0]["wall0"] = "wall|1|9.00|9.00|9.00|9.99"

    bad = {
        "missing_position.json": broken(rect, no_child_position),
        "unknown_asset.json": broken(rect, unknown_asset),
        "two_vertex_room.json": broken(rect, two_vertex_room),
        "unknown_wall.json": broken(rect, unknown_wall),
    }
    for name, h in bad.items():
        write_json(os.path.join("broken", name), h)
    # good, bad, good, bad, good, not JSON: for --keep-going
    write_jsonl_gz(os.path.join("broken", "mixed.jsonl.gz"), [
        rect, bad["unknown_asset.json"], l_shape, bad["unknown_wall.json"], four, '{"rooms": [',
    ])


if __name__ == "__main__":
    main()
