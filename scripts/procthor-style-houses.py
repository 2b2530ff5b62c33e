#!/usr/bin/env python3
"""Writes ProcTHOR-10K-style houses (ProcTHOR house schema "1.0.0") as one .jsonl.gz.

The real ProcTHOR-10K files are not available everywhere, so this is our own
generator of houses that look like them, for measuring the navigation agent:

- 4 to 10 rooms (LivingRoom, Kitchen, Bedroom, Bathroom) on a 0.25 m grid: a
  "public" strip (living room(s) and kitchen side by side) with one or two rows
  of bedrooms and bathrooms along it. The outline is a rectangle or an L; rooms
  share walls. L-shaped rooms come from a bedroom with an en-suite bathroom in
  one corner, or from the end room of the public strip wrapping round the end
  of a shorter bedroom row.
- Doors 0.75-1.0 m wide between adjacent rooms, forming a tree from the public
  rooms plus a few extra loops; bathrooms get exactly one door; some bedrooms and
  bathrooms are reached only through another room; living room <-> kitchen is
  sometimes an open doorway (a Doorframe asset, no panel). Windows sit on
  exterior walls.
- Furniture drawn by objectType from ProcTHOR's real asset database (so every
  size is real) and placed against walls (beds, sofas, fridges, counters, TV
  stands, dressers, desks, toilets, sinks, ...) or in the room (coffee and
  dining tables with chairs, islands), never overlapping, always inside its
  room, keeping about 1 m in front of every door free and tall furniture out of
  windows; 8 to 25 small objects stand on tables, counters, dressers, desks
  and TV stands (children in the schema); plants stand on floors and tables.
- Every placement is checked with our own coarse reachability test (0.1 m
  cells, obstacles grown by 0.25 m, a little more than the agent's 0.18 m
  radius): each room's free floor stays one piece connecting its doors, and
  every object has reachable floor within 0.9 m. Each house holds at least 3 of
  the six HM3D goal categories (bed, chair, sofa, plant, toilet, TV).

Walls follow ProcTHOR's layout: one face per room side and neighbour (a side
is split where the room on its other side changes), running clockwise seen
from above, interior walls written once per room, `wall|exterior|...` faces
(top edge first) outside. Door and window holes are in wall0's frame.

Deterministic: the same --seed and --count give the same bytes (every house
draws from its own random.Random keyed by seed and index; gzip mtime is 0).
Standard library only.

Usage:
  python3 scripts/procthor-style-houses.py --count 60 --seed 1 --out houses.jsonl.gz
  pigeon scene import-procthor houses.jsonl.gz --out scenes/
"""

import argparse
import glob
import gzip
import io
import json
import math
import os
import random
import sys

G = 0.25  # plan lattice, metres
WALL_HALF = 0.05  # pigeon's walls are 0.1 m thick, centred on the face
REACH_CELL = 0.1  # our reachability raster
CLEAR = 0.25  # obstacle growth of our reachability check (agent radius is 0.18 m)
GOAL_NEAR = 0.9  # an object needs reachable floor this close (goal radius is 1.0 m)
DOOR_FREE = 1.0  # keep this deep in front of every door free of furniture
HM3D_TYPES = {"Bed": "bed", "Chair": "chair", "Sofa": "sofa", "HousePlant": "plant",
              "Toilet": "toilet", "Television": "tv"}

# what may stand on what (objectType of the surface -> objectTypes of small objects)
SURFACES = {
    "CounterTop": ["Mug", "Bowl", "Apple", "Bread", "CoffeeMachine", "Toaster", "Kettle", "Pot", "Pan",
                   "Plate", "SoapBottle", "Tomato", "Potato", "Lettuce", "PepperShaker", "SaltShaker",
                   "Cup", "Knife", "Spatula", "DishSponge", "PaperTowelRoll", "WineBottle", "Microwave",
                   "Egg", "Ladle", "Bottle", "Vase", "HousePlant"],
    "DiningTable": ["Bowl", "Plate", "Mug", "Cup", "Vase", "Apple", "Bread", "Candle", "HousePlant",
                    "SaltShaker", "PepperShaker", "WineBottle", "Newspaper", "Laptop", "Book"],
    "CoffeeTable": ["RemoteControl", "Book", "Vase", "Newspaper", "Laptop", "Candle", "Statue", "Box",
                    "TissueBox", "Bowl", "HousePlant", "KeyChain", "CellPhone", "Watch"],
    "SideTable": ["AlarmClock", "DeskLamp", "Book", "CellPhone", "Vase", "Candle", "Watch", "KeyChain",
                  "HousePlant", "RemoteControl", "Mug", "CreditCard"],
    "Dresser": ["Vase", "Box", "Statue", "Book", "AlarmClock", "HousePlant", "Laptop", "Candle",
                "DeskLamp", "TeddyBear", "CellPhone", "Watch"],
    "Desk": ["Laptop", "DeskLamp", "Book", "Pen", "Pencil", "CellPhone", "Mug", "AlarmClock", "Statue",
             "HousePlant", "CD"],
    "TVStand": ["Vase", "Statue", "Book", "RemoteControl", "Candle", "HousePlant", "Box"],
    "Sink": ["SoapBottle", "SoapBar"],
}
NOT_SMALL = ("Television", "Sink")  # children that are fixtures, not small objects


# ----------------------------------------------------------------------------
# asset database


def locate_asset_db():
    """$PIGEON_PROCTHOR_ASSET_DB, the importable procthor package, $VIRTUAL_ENV, then ./.venv
    (and the .venv next to this script's repository): the order pigeon's importer uses."""
    tried = []
    env = os.environ.get("PIGEON_PROCTHOR_ASSET_DB")
    if env:
        return env
    try:
        import procthor  # noqa: F401  (only to find its data directory)
        p = os.path.join(os.path.dirname(procthor.__file__), "databases", "asset-database.json")
        if os.path.isfile(p):
            return p
        tried.append(p)
    except ImportError:
        tried.append("import procthor")
    roots = []
    if os.environ.get("VIRTUAL_ENV"):
        roots.append(os.environ["VIRTUAL_ENV"])
    roots.append(".venv")
    roots.append(os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", ".venv"))
    for root in roots:
        pattern = os.path.join(root, "lib", "python*", "site-packages", "procthor", "databases",
                               "asset-database.json")
        hits = sorted(glob.glob(pattern))
        if hits:
            return hits[0]
        tried.append(pattern)
    sys.exit("no ProcTHOR asset database found (tried: " + "; ".join(tried) + "); pass --asset-db or "
             "`pip install --no-deps procthor==0.0.1.dev2`")


class Asset:
    __slots__ = ("id", "type", "w", "h", "d")

    def __init__(self, aid, t, w, h, d):
        self.id, self.type, self.w, self.h, self.d = aid, t, w, h, d


class Assets:
    def __init__(self, path):
        with open(path) as f:
            raw = json.load(f)
        entries = []
        if isinstance(raw, dict):
            for key, lst in raw.items():
                for a in lst:
                    entries.append((a, a.get("objectType") or key))
        else:
            entries = [(a, a.get("objectType", "")) for a in raw]
        self.by_type = {}
        for a, t in entries:
            b = a["boundingBox"]
            self.by_type.setdefault(t, []).append(Asset(a["assetId"], t, b["x"], b["y"], b["z"]))
        for lst in self.by_type.values():
            lst.sort(key=lambda a: a.id)
        self.path = path

    def of(self, t, pred=None):
        return [a for a in self.by_type.get(t, []) if pred is None or pred(a)]

    def pick(self, rng, t, pred=None):
        c = self.of(t, pred)
        return rng.choice(c) if c else None


# ----------------------------------------------------------------------------
# small geometry helpers


def v(x, y, z):
    return {"x": round(x, 4), "y": round(y, 4), "z": round(z, 4)}


def fmt(a):
    return f"{a:.2f}"


def rot_of_normal(n):
    """Unity yaw that turns an asset's front (+z at yaw 0) to face plan direction n."""
    return {(0, 1): 0, (1, 0): 90, (0, -1): 180, (-1, 0): 270}[n]


def normal_of_rot(r):
    return {0: (0, 1), 90: (1, 0), 180: (0, -1), 270: (-1, 0)}[r % 360]


def half_extents(w, d, rot):
    return (w / 2, d / 2) if rot % 180 == 0 else (d / 2, w / 2)


def box(cx, cz, hx, hz):
    return (cx - hx, cz - hz, cx + hx, cz + hz)


def overlap(a, b, gap=0.0):
    return a[0] < b[2] + gap and b[0] < a[2] + gap and a[1] < b[3] + gap and b[1] < a[3] + gap


def grow(b, r):
    return (b[0] - r, b[1] - r, b[2] + r, b[3] + r)


def point_box_dist(x, z, b):
    dx = max(b[0] - x, 0.0, x - b[2])
    dz = max(b[1] - z, 0.0, z - b[3])
    return math.hypot(dx, dz)


# ----------------------------------------------------------------------------
# floor plan


class Plan:
    """Rooms as cell sets on the G lattice; lab[i][j] is the room index or -1."""

    def __init__(self, nx, nz):
        self.nx, self.nz = nx, nz
        self.lab = [[-1] * nz for _ in range(nx)]
        self.types = []

    def at(self, i, j):
        if 0 <= i < self.nx and 0 <= j < self.nz:
            return self.lab[i][j]
        return -1

    def add(self, room_type, rects):
        k = len(self.types)
        self.types.append(room_type)
        for (x0, z0, x1, z1) in rects:
            for i in range(x0, x1):
                for j in range(z0, z1):
                    assert self.lab[i][j] == -1
                    self.lab[i][j] = k
        return k


def trace(plan, k):
    """The counter-clockwise corner list (cells) of room k's region (one simple polygon)."""
    nxt = {}
    for i in range(plan.nx):
        for j in range(plan.nz):
            if plan.lab[i][j] != k:
                continue
            if plan.at(i, j - 1) != k:
                nxt[(i, j)] = (i + 1, j)
            if plan.at(i + 1, j) != k:
                nxt[(i + 1, j)] = (i + 1, j + 1)
            if plan.at(i, j + 1) != k:
                nxt[(i + 1, j + 1)] = (i, j + 1)
            if plan.at(i - 1, j) != k:
                nxt[(i, j + 1)] = (i, j)
    start = min(nxt)
    pts = [start]
    p = nxt[start]
    while p != start:
        pts.append(p)
        p = nxt[p]
    if len(pts) != len(nxt):
        return None  # several loops: not one simple region
    out = []
    n = len(pts)
    for idx in range(n):
        a, b, c = pts[idx - 1], pts[idx], pts[(idx + 1) % n]
        if (b[0] - a[0]) * (c[1] - b[1]) - (b[1] - a[1]) * (c[0] - b[0]) != 0:
            out.append(b)
    return out


def outline_corners(plan):
    """Corner count of the union of all rooms (4: rectangle, 6: L)."""
    k = len(plan.types)
    saved = [row[:] for row in plan.lab]
    for i in range(plan.nx):
        for j in range(plan.nz):
            if plan.lab[i][j] >= 0:
                plan.lab[i][j] = k
    poly = trace(plan, k)
    plan.lab = saved
    return len(poly) if poly else 0


def runs_of(plan):
    """Maximal boundary pieces with one room (or outside) on each side.
    Each: dict(axis 'h' (z = c) or 'v' (x = c), c, s0, s1 (cells), a, b) where for 'h'
    a is the room below (smaller z) and b above; for 'v' a is left, b right."""
    out = []
    for j in range(plan.nz + 1):
        i = 0
        while i < plan.nx:
            a, b = plan.at(i, j - 1), plan.at(i, j)
            if a == b:
                i += 1
                continue
            i0 = i
            while i < plan.nx and plan.at(i, j - 1) == a and plan.at(i, j) == b:
                i += 1
            out.append({"axis": "h", "c": j, "s0": i0, "s1": i, "a": a, "b": b})
    for i in range(plan.nx + 1):
        j = 0
        while j < plan.nz:
            a, b = plan.at(i - 1, j), plan.at(i, j)
            if a == b:
                j += 1
                continue
            j0 = j
            while j < plan.nz and plan.at(i - 1, j) == a and plan.at(i, j) == b:
                j += 1
            out.append({"axis": "v", "c": i, "s0": j0, "s1": j, "a": a, "b": b})
    for r in out:
        r["len"] = (r["s1"] - r["s0"]) * G
    return out


def run_point(r, s):
    """Plan point (metres) at distance s along run r from its low end."""
    if r["axis"] == "h":
        return (r["s0"] * G + s, r["c"] * G)
    return (r["c"] * G, r["s0"] * G + s)


def run_inward(r, room):
    """Unit normal into `room` from run r."""
    if r["axis"] == "h":
        return (0, -1) if r["a"] == room else (0, 1)
    return (-1, 0) if r["a"] == room else (1, 0)


def q(m):
    return max(1, int(round(m / G)))


def propose_plan(rng, n_rooms, want_l):
    """One random layout attempt; None when the draw does not make a valid house."""
    n_priv = n_rooms - 2
    n_live = 1
    if n_rooms >= 8 and rng.random() < 0.35:
        n_live = 2
        n_priv -= 1
    n_bed = min(max(1, round(n_priv * rng.uniform(0.5, 0.7))), n_priv - 1)
    n_bath = n_priv - n_bed
    mech = rng.choice(["ensuite", "extend"]) if want_l else None

    public = ["Kitchen"] + ["LivingRoom"] * n_live
    rng.shuffle(public)
    if mech == "extend" and public[-1] != "LivingRoom" and rng.random() < 0.7:
        public.remove("LivingRoom")
        public.append("LivingRoom")
    dp = q(rng.uniform(3.75, 5.5))
    pw = []
    for t in public:
        if t == "LivingRoom":
            pw.append(q(min(7.0, max(3.75, rng.uniform(18, 34) / (dp * G)))))
        else:
            pw.append(q(min(5.5, max(3.0, rng.uniform(10, 18) / (dp * G)))))

    slots = ["bed"] * n_bed + ["bath"] * n_bath
    if mech == "ensuite":
        slots.remove("bed")
        slots.remove("bath")
        slots.append("ensuite")
        if n_bath >= 2 and n_bed >= 2 and rng.random() < 0.3:
            slots.remove("bed")
            slots.remove("bath")
            slots.append("ensuite")
    rng.shuffle(slots)
    two_rows = len(slots) >= 5 or (len(slots) == 4 and rng.random() < 0.5)
    rows = [[], []] if two_rows else [[]]
    for idx, s in enumerate(slots):
        rows[idx % len(rows)].append(s)
    depths = []
    widths = []
    for row in rows:
        dq = q(rng.uniform(4.0, 4.75)) if "ensuite" in row else q(rng.uniform(3.0, 4.25))
        depths.append(dq)
        ws = []
        for s in row:
            if s == "bed":
                ws.append(q(rng.uniform(2.75, 4.5)))
            elif s == "bath":
                ws.append(q(rng.uniform(2.0, 2.75)))
            else:
                ws.append(q(rng.uniform(3.75, 5.0)))
        widths.append(ws)

    max_w = {"bed": q(5.5), "bath": q(2.75), "ensuite": q(5.5)}
    min_w = {"bed": q(2.75), "bath": q(2.0), "ensuite": q(3.75)}
    pmax = [q(7.5) if t == "LivingRoom" else q(6.0) for t in public]
    pmin = [q(3.75) if t == "LivingRoom" else q(3.0) for t in public]

    def grow_list(ws, kinds, lim, need, step=1):
        """Add (step=1) or remove (step=-1) `need` cells over ws within lim; returns what is left."""
        order = list(range(len(ws)))
        while need > 0:
            moved = False
            rng.shuffle(order)
            for idx in order:
                if need == 0:
                    break
                k = kinds[idx]
                if (step > 0 and ws[idx] < lim[k]) or (step < 0 and ws[idx] > lim[k]):
                    ws[idx] += step
                    need -= 1
                    moved = True
            if not moved:
                break
        return need

    def public_len():
        return sum(pw)

    # bring the rows and the public strip to the same length, except where a notch or an
    # extension is wanted
    notch_row = None
    if mech == "extend":
        notch_row = rng.randrange(len(rows))
    elif not want_l and rng.random() < 0.4:
        notch_row = rng.randrange(len(rows))
    pkinds = list(range(len(public)))
    pmax_d = dict(enumerate(pmax))
    pmin_d = dict(enumerate(pmin))
    longest = max(sum(w) for w in widths)
    if longest > public_len():
        grow_list(pw, pkinds, pmax_d, longest - public_len(), 1)
    for ri, ws in enumerate(widths):
        if ri == notch_row:
            continue
        gap = public_len() - sum(ws)
        if gap > 0:
            grow_list(ws, rows[ri], max_w, gap, 1)
        elif gap < 0:
            grow_list(ws, rows[ri], min_w, -gap, -1)
        gap = public_len() - sum(ws)
        if gap > 0:
            left = grow_list(pw, pkinds, pmin_d, gap, -1)
            if left:
                return None
            # the strip got shorter: earlier rows must follow
        if gap < 0:
            return None
    for ri, ws in enumerate(widths):
        if ri != notch_row and sum(ws) != public_len():
            gap = public_len() - sum(ws)
            if gap > 0:
                grow_list(ws, rows[ri], max_w, gap, 1)
            else:
                grow_list(ws, rows[ri], min_w, -gap, -1)
            if sum(ws) != public_len():
                return None
    ext = None
    if notch_row is not None:
        ws = widths[notch_row]
        gap = public_len() - sum(ws)
        if mech == "extend":
            want = q(rng.uniform(2.5, 3.5))
            if gap < want:
                grow_list(ws, rows[notch_row], min_w, want - gap, -1)
            gap = public_len() - sum(ws)
            if gap < want:
                grow_list(pw, pkinds, pmax_d, want - gap, 1)
            gap = public_len() - sum(ws)
            if gap < q(2.5) or pw[-1] < gap + q(1.5):
                return None
            depth = depths[notch_row] if rng.random() < 0.6 else q(rng.uniform(2.5, depths[notch_row] * G))
            ext = (notch_row, sum(ws), public_len(), min(depth, depths[notch_row]))
        elif abs(gap) < q(1.5):
            return None

    # lay the strips out: row 0 above the public strip (z > dp), row 1 below (z < 0)
    below = depths[1] if len(rows) == 2 else 0
    total_x = max([public_len()] + [sum(w) for w in widths])
    total_z = below + dp + depths[0]
    plan = Plan(total_x, total_z)
    z_pub = below
    rooms = []  # (type, rects, tag)
    x = 0
    for t, w in zip(public, pw):
        rects = [(x, z_pub, x + w, z_pub + dp)]
        rooms.append([t, rects, "public"])
        x += w
    if ext is not None:
        ri, x0, x1, dep = ext
        if ri == 0:
            rooms[-1][1].append((x0, z_pub + dp, x1, z_pub + dp + dep))
        else:
            rooms[-1][1].append((x0, z_pub - dep, x1, z_pub))
    ensuite_pairs = []
    for ri, (row, ws) in enumerate(zip(rows, widths)):
        dq = depths[ri]
        z0, z1 = (z_pub + dp, z_pub + dp + dq) if ri == 0 else (z_pub - dq, z_pub)
        x = 0
        for s, w in zip(row, ws):
            if s == "bed":
                rooms.append(["Bedroom", [(x, z0, x + w, z1)], "row"])
            elif s == "bath":
                rooms.append(["Bathroom", [(x, z0, x + w, z1)], "row"])
            else:
                bw = min(q(rng.uniform(2.0, 2.5)), w - q(1.5))
                bd = min(q(rng.uniform(1.75, 2.25)), dq - q(2.5))
                if bw < q(1.75) or bd < q(1.75):
                    return None
                left = rng.random() < 0.5
                bx0, bx1 = (x, x + bw) if left else (x + w - bw, x + w)
                if ri == 0:  # exterior side is z1
                    bath = (bx0, z1 - bd, bx1, z1)
                    main = (x, z0, x + w, z1 - bd)
                    arm = (bx1, z1 - bd, x + w, z1) if left else (x, z1 - bd, bx0, z1)
                else:
                    bath = (bx0, z0, bx1, z0 + bd)
                    main = (x, z0 + bd, x + w, z1)
                    arm = (bx1, z0, x + w, z0 + bd) if left else (x, z0, bx0, z0 + bd)
                bed_i = len(rooms)
                rooms.append(["Bedroom", [main, arm], "row"])
                rooms.append(["Bathroom", [bath], "ensuite"])
                ensuite_pairs.append((bed_i + 1, bed_i))
            x += w
    for t, rects, _ in rooms:
        plan.add(t, rects)
    plan.tags = [tag for _, _, tag in rooms]
    plan.ensuite = dict(ensuite_pairs)  # bathroom -> its bedroom
    return plan


def transformed(plan, rng):
    """The plan under one of the 8 symmetries of the grid (so strips run either way)."""
    swap, fx, fz = rng.random() < 0.5, rng.random() < 0.5, rng.random() < 0.5
    nx, nz = (plan.nz, plan.nx) if swap else (plan.nx, plan.nz)
    out = Plan(nx, nz)
    out.types = plan.types
    out.tags = plan.tags
    out.ensuite = plan.ensuite
    for i in range(plan.nx):
        for j in range(plan.nz):
            a, b = (j, i) if swap else (i, j)
            if fx:
                a = nx - 1 - a
            if fz:
                b = nz - 1 - b
            out.lab[a][b] = plan.lab[i][j]
    return out


def room_dims_ok(plan, polys):
    for k, poly in enumerate(polys):
        if poly is None or len(poly) not in (4, 6):
            return False
        xs = [p[0] for p in poly]
        zs = [p[1] for p in poly]
        w, d = (max(xs) - min(xs)) * G, (max(zs) - min(zs)) * G
        lo = 1.75 if plan.types[k] == "Bathroom" else 2.5
        hi = 4.5 if plan.types[k] == "Bathroom" else 7.5
        if min(w, d) < lo or max(w, d) > hi:
            return False
    return True


# ----------------------------------------------------------------------------
# doors and windows


def choose_doors(plan, runs, rng):
    """Door list [(run index, room0, room1, open_doorway)] connecting every room, or None."""
    n = len(plan.types)
    shared = {}  # (lo, hi) -> run indices long enough for a door
    for idx, r in enumerate(runs):
        if r["a"] >= 0 and r["b"] >= 0 and r["len"] >= 1.5:
            key = (min(r["a"], r["b"]), max(r["a"], r["b"]))
            shared.setdefault(key, []).append(idx)

    def adjacent(u, w):
        return shared.get((min(u, w), max(u, w)), [])

    doors = []
    linked = set()

    def link(u, w, open_way=False):
        cands = adjacent(u, w)
        best = max(cands, key=lambda i: (runs[i]["len"], -i))
        # a random long-enough run, the longest twice as likely
        pick = rng.choice(cands + [best])
        doors.append((pick, u, w, open_way))
        linked.add((min(u, w), max(u, w)))

    public = [k for k in range(n) if plan.tags[k] == "public"]
    reached = set(public[:1])
    # the public rooms are a chain along the strip
    pending = public[1:]
    while pending:
        progress = False
        for k in list(pending):
            nbrs = [u for u in reached if adjacent(k, u)]
            if nbrs:
                u = rng.choice(sorted(nbrs))
                kinds = {plan.types[k], plan.types[u]}
                link(k, u, open_way=kinds == {"LivingRoom", "Kitchen"} and rng.random() < 0.45)
                reached.add(k)
                pending.remove(k)
                progress = True
        if not progress:
            return None
    for bath, bed in plan.ensuite.items():
        if not adjacent(bath, bed):
            return None
    rest = [k for k in range(n) if k not in reached and k not in plan.ensuite]
    weights = {"Bedroom": {"LivingRoom": 3.0, "Kitchen": 0.7, "Bedroom": 1.2},
               "Bathroom": {"LivingRoom": 2.0, "Kitchen": 0.5, "Bedroom": 1.5}}
    while rest:
        progress = False
        rng.shuffle(rest)
        for k in list(rest):
            nbrs = sorted(u for u in reached if adjacent(k, u) and plan.types[u] != "Bathroom")
            if not nbrs:
                continue
            ws = [weights[plan.types[k]].get(plan.types[u], 0.5) for u in nbrs]
            u = rng.choices(nbrs, ws)[0]
            link(k, u)
            reached.add(k)
            rest.remove(k)
            progress = True
        if not progress:
            return None
    for bath, bed in sorted(plan.ensuite.items()):
        link(bath, bed)
        reached.add(bath)
    # a few extra doors make loops (never into a bathroom)
    for (u, w), _ in sorted(shared.items()):
        if (u, w) in linked or "Bathroom" in (plan.types[u], plan.types[w]):
            continue
        if rng.random() < 0.15:
            link(u, w)
    return doors


# ----------------------------------------------------------------------------
# one house


class RoomCtx:
    """Placement state of one room."""

    def __init__(self, house, k):
        self.h = house
        self.k = k
        self.type = house.plan.types[k]
        poly = house.polys[k]
        self.poly = [(p[0] * G, p[1] * G) for p in poly]
        self.area = polygon_area(self.poly)
        self.edges = []
        for i in range(len(self.poly)):
            a, b = self.poly[i], self.poly[(i + 1) % len(self.poly)]
            L = math.hypot(b[0] - a[0], b[1] - a[1])
            u = (round((b[0] - a[0]) / L), round((b[1] - a[1]) / L))
            n = (-u[1], u[0])  # counter-clockwise polygon: inside is on the left
            self.edges.append({"a": a, "b": b, "len": L, "u": u, "n": n})
        self.objects = []  # placed records
        self.keepout = []  # boxes no floor object may overlap
        self.windows = []  # (box in front of the window, sill height)
        self.door_zones = []  # thin boxes in front of door holes, kept free of hanging things
        self.seeds = []
        xs = [p[0] for p in self.poly]
        zs = [p[1] for p in self.poly]
        self.bbox = (min(xs), min(zs), max(xs), max(zs))
        self.wall_segments = []

    # -- geometry

    def inside(self, b):
        eps = 1e-6
        i0, i1 = int(math.floor((b[0] + eps) / G)), int(math.floor((b[2] - eps) / G))
        j0, j1 = int(math.floor((b[1] + eps) / G)), int(math.floor((b[3] - eps) / G))
        for i in range(i0, i1 + 1):
            for j in range(j0, j1 + 1):
                if self.h.plan.at(i, j) != self.k:
                    return False
        return True

    def free(self, b, gap=0.03):
        if not self.inside(b):
            return False
        for kb in self.keepout:
            if overlap(b, kb):
                return False
        for o in self.objects:
            if not o["blocks"]:
                continue
            if overlap(b, o["box"], gap):
                return False
        return True

    def clear_of_windows(self, b, height):
        for wb, sill in self.windows:
            if height > sill - 0.02 and overlap(b, wb):
                return False
        return True

    # -- reachability

    def build_raster(self):
        x0, z0, x1, z1 = self.bbox
        self.rnx = int(math.ceil((x1 - x0) / REACH_CELL))
        self.rnz = int(math.ceil((z1 - z0) / REACH_CELL))
        base = []
        lim = WALL_HALF + CLEAR
        for i in range(self.rnx):
            cx = x0 + (i + 0.5) * REACH_CELL
            for j in range(self.rnz):
                cz = z0 + (j + 0.5) * REACH_CELL
                ok = self.h.plan.at(int(cx // G), int(cz // G)) == self.k
                if ok:
                    for (ax, az, bx, bz) in self.wall_segments:
                        if point_box_dist(cx, cz, (ax, az, bx, bz)) < lim:
                            ok = False
                            break
                base.append(ok)
        self.base = base
        self.seed_cells = []
        for (sx, sz) in self.seeds:
            i = min(self.rnx - 1, max(0, int((sx - x0) / REACH_CELL)))
            j = min(self.rnz - 1, max(0, int((sz - z0) / REACH_CELL)))
            self.seed_cells.append(i * self.rnz + j)

    def reach(self, objects):
        """Cells reachable from the first door, or None when a door is cut off or a large
        pocket of floor is left unreachable."""
        x0, z0 = self.bbox[0], self.bbox[1]
        free = list(self.base)
        nz = self.rnz
        for o in objects:
            if not o["blocks"]:
                continue
            b = grow(o["box"], CLEAR)
            i0 = max(0, int(math.ceil((b[0] - x0) / REACH_CELL - 0.5)))
            i1 = min(self.rnx - 1, int(math.floor((b[2] - x0) / REACH_CELL - 0.5)))
            j0 = max(0, int(math.ceil((b[1] - z0) / REACH_CELL - 0.5)))
            j1 = min(nz - 1, int(math.floor((b[3] - z0) / REACH_CELL - 0.5)))
            for i in range(i0, i1 + 1):
                row = i * nz
                for j in range(j0, j1 + 1):
                    free[row + j] = False
        if not self.seed_cells or not free[self.seed_cells[0]]:
            return None
        seen = bytearray(len(free))
        stack = [self.seed_cells[0]]
        seen[self.seed_cells[0]] = 1
        count = 0
        while stack:
            c = stack.pop()
            count += 1
            i, j = divmod(c, nz)
            if i > 0 and free[c - nz] and not seen[c - nz]:
                seen[c - nz] = 1
                stack.append(c - nz)
            if i < self.rnx - 1 and free[c + nz] and not seen[c + nz]:
                seen[c + nz] = 1
                stack.append(c + nz)
            if j > 0 and free[c - 1] and not seen[c - 1]:
                seen[c - 1] = 1
                stack.append(c - 1)
            if j < nz - 1 and free[c + 1] and not seen[c + 1]:
                seen[c + 1] = 1
                stack.append(c + 1)
        for s in self.seed_cells:
            if not seen[s]:
                return None
        if sum(free) - count > 25:  # more than 0.25 m^2 of floor cut off
            return None
        return seen

    def near_reachable(self, seen, b):
        x0, z0 = self.bbox[0], self.bbox[1]
        g = grow(b, GOAL_NEAR)
        i0 = max(0, int((g[0] - x0) / REACH_CELL))
        i1 = min(self.rnx - 1, int((g[2] - x0) / REACH_CELL))
        j0 = max(0, int((g[1] - z0) / REACH_CELL))
        j1 = min(self.rnz - 1, int((g[3] - z0) / REACH_CELL))
        for i in range(i0, i1 + 1):
            cx = x0 + (i + 0.5) * REACH_CELL
            for j in range(j0, j1 + 1):
                if seen[i * self.rnz + j]:
                    cz = z0 + (j + 0.5) * REACH_CELL
                    if point_box_dist(cx, cz, b) <= GOAL_NEAR:
                        return True
        return False

    def accept(self, rec):
        """Add rec if the room stays connected and every object stays reachable."""
        trial = self.objects + [rec]
        seen = self.reach(trial)
        if seen is None:
            return False
        for o in trial:
            if not self.near_reachable(seen, o["box"]):
                return False
        self.objects.append(rec)
        return True

    # -- placement

    def record(self, asset, cx, cz, rot, y=None, blocks=True):
        hx, hz = half_extents(asset.w, asset.d, rot)
        return {"asset": asset, "cx": cx, "cz": cz, "rot": rot % 360,
                "y": asset.h / 2 if y is None else y, "box": box(cx, cz, hx, hz),
                "blocks": blocks, "children": [], "room": self.k}

    def at_wall(self, asset, e, t, gap=0.01):
        """Record for asset with its back to edge e, centred t along it, facing into the room."""
        a, u, n = e["a"], e["u"], e["n"]
        off = asset.d / 2 + gap
        cx = a[0] + u[0] * t + n[0] * off
        cz = a[1] + u[1] * t + n[1] * off
        return self.record(asset, cx, cz, rot_of_normal(n))

    def try_record(self, rec):
        if not self.free(rec["box"]):
            return False
        if not self.clear_of_windows(rec["box"], rec["asset"].h):
            return False
        return self.accept(rec)

    def wall_spots(self, rng, width, corner=False, tries=24, edges=None):
        """Candidate (edge, t) pairs for something `width` wide along a wall."""
        es = [e for e in (edges if edges is not None else self.edges) if e["len"] >= width + 0.05]
        out = []
        if not es:
            return out
        weights = [e["len"] for e in es]
        for _ in range(tries):
            e = rng.choices(es, weights)[0]
            lo, hi = width / 2 + 0.02, e["len"] - width / 2 - 0.02
            if corner or rng.random() < 0.3:
                t = lo if rng.random() < 0.5 else hi
            else:
                t = rng.uniform(lo, hi)
            out.append((e, t))
        return out

    def place_wall(self, rng, asset, corner=False, tries=24, edges=None):
        for e, t in self.wall_spots(rng, asset.w, corner, tries, edges):
            rec = self.at_wall(asset, e, t)
            if self.try_record(rec):
                rec["edge"], rec["t"] = e, t
                return rec
        return None

    def place_type_wall(self, rng, t, pred=None, corner=False, tries=24, attempts=4, required=False):
        for _ in range(attempts):
            asset = self.h.assets.pick(rng, t, pred)
            if asset is None:
                return None
            rec = self.place_wall(rng, asset, corner, tries)
            if rec:
                return rec
        if required:  # every asset from the smallest, every edge, a fine step
            for asset in sorted(self.h.assets.of(t, pred), key=lambda a: (a.w * a.d, a.id))[:8]:
                for e in self.edges:
                    steps = int((e["len"] - asset.w) / 0.1)
                    for s in range(max(0, steps) + 1):
                        tt = asset.w / 2 + 0.02 + s * 0.1
                        if tt > e["len"] - asset.w / 2 - 0.02 + 1e-9:
                            break
                        rec = self.at_wall(asset, e, tt)
                        if self.try_record(rec):
                            rec["edge"], rec["t"] = e, tt
                            return rec
        return None

    def place_free(self, rng, asset, margin, tries=30, rot=None):
        """Somewhere in the room with `margin` clear around it."""
        x0, z0, x1, z1 = self.bbox
        for _ in range(tries):
            r = rot if rot is not None else rng.choice([0, 90])
            hx, hz = half_extents(asset.w, asset.d, r)
            if x1 - x0 < 2 * (hx + margin) or z1 - z0 < 2 * (hz + margin):
                return None
            cx = rng.uniform(x0 + hx + margin, x1 - hx - margin)
            cz = rng.uniform(z0 + hz + margin, z1 - hz - margin)
            cx, cz = round(cx / 0.05) * 0.05, round(cz / 0.05) * 0.05
            rec = self.record(asset, cx, cz, r)
            if not self.free(grow(rec["box"], margin)) or not self.free(rec["box"]):
                continue
            if self.accept(rec):
                return rec
        return None


def polygon_area(p):
    s = 0.0
    for i in range(len(p)):
        a, b = p[i], p[(i + 1) % len(p)]
        s += a[0] * b[1] - b[0] * a[1]
    return abs(s) / 2


class House:
    def __init__(self, assets, rng, plan, runs, doors, height, door_width=(0.75, 1.0)):
        self.door_width = door_width
        self.assets = assets
        self.rng = rng
        self.plan = plan
        self.runs = runs
        self.door_list = doors
        self.height = height
        self.polys = [trace(plan, k) for k in range(len(plan.types))]
        self.rooms = [RoomCtx(self, k) for k in range(len(plan.types))]
        self.walls = []
        self.doors = []
        self.windows = []
        self.face_of = {}  # (run index, room or 'ext') -> wall id
        self.small_count = 0

    # -- walls

    def room_num(self, k):
        return k + 2

    def build_structure(self):
        """Wall faces, then doors and windows (their holes need the faces), then the wall
        pieces (faces minus door openings) our reachability check measures against."""
        self.door_spans = []  # (run index, (start, end)) of doors
        self.window_spans = []
        self.build_faces()
        self.build_doors()
        self.build_windows()
        self.build_pieces()

    def build_faces(self):
        h = self.height
        for idx, r in enumerate(self.runs):
            lo = run_point(r, 0.0)
            hi = run_point(r, r["len"])
            for room, first in ((r["a"], True), (r["b"], False)):
                if room < 0:
                    continue
                # faces run clockwise seen from above: the room below a z line ('h') runs +x
                # along it, the one above -x; the room left of an x line ('v') runs -z, right +z
                plus = first if r["axis"] == "h" else not first
                a, b = (lo, hi) if plus else (hi, lo)
                num = self.room_num(room)
                wid = f"wall|{num}|{fmt(lo[0])}|{fmt(lo[1])}|{fmt(hi[0])}|{fmt(hi[1])}"
                self.walls.append({
                    "id": wid, "roomId": f"room|{num}",
                    "polygon": [v(a[0], 0, a[1]), v(b[0], 0, b[1]), v(a[0], h, a[1]), v(b[0], h, b[1])],
                    "material": {"name": "PureWhite"},
                })
                self.face_of[(idx, room)] = (wid, a)
                if min(r["a"], r["b"]) < 0:
                    # the outside face runs the other way; ProcTHOR lists its top edge first
                    eid = f"wall|exterior|{fmt(lo[0])}|{fmt(lo[1])}|{fmt(hi[0])}|{fmt(hi[1])}"
                    self.walls.append({
                        "id": eid, "roomId": "exterior",
                        "polygon": [v(b[0], h, b[1]), v(a[0], h, a[1]), v(b[0], 0, b[1]), v(a[0], 0, a[1])],
                        "material": {"name": "BrownDrywall"},
                    })
                    self.face_of[(idx, "ext")] = (eid, b)

    def build_pieces(self):
        for k, rc in enumerate(self.rooms):
            segs = []
            for idx, r in enumerate(self.runs):
                if k not in (r["a"], r["b"]):
                    continue
                spans = sorted(sp for (ri, sp) in self.door_spans if ri == idx)
                s = 0.0
                for (d0, d1) in spans + [(r["len"], r["len"])]:
                    if d0 > s:
                        p0, p1 = run_point(r, s), run_point(r, d0)
                        segs.append((min(p0[0], p1[0]), min(p0[1], p1[1]),
                                     max(p0[0], p1[0]), max(p0[1], p1[1])))
                    s = max(s, d1)
            rc.wall_segments = segs

    def hole_x(self, idx, key, off, width):
        """wall-local x range of an opening at [off, off + width] from the run's low end."""
        wid, start = self.face_of[(idx, key)]
        r = self.runs[idx]
        lo = run_point(r, 0.0)
        if abs(start[0] - lo[0]) < 1e-9 and abs(start[1] - lo[1]) < 1e-9:
            return wid, off, off + width
        return wid, r["len"] - off - width, r["len"] - off

    def build_doors(self):
        rng = self.rng
        used = {}
        for n_door, (idx, r0, r1, open_way) in enumerate(self.door_list):
            r = self.runs[idx]
            width = round(rng.uniform(*self.door_width), 2)
            lo_off, hi_off = 0.3, r["len"] - width - 0.3
            if hi_off < lo_off:
                continue  # the wall piece is too short; the house is drawn again
            taken = used.setdefault(idx, [])
            for _ in range(20):
                off = round(rng.uniform(lo_off, hi_off), 2)
                if all(off + width + 0.3 < a or off > b + 0.3 for a, b in taken):
                    break
            else:
                continue
            taken.append((off, off + width))
            self.door_spans.append((idx, (off, off + width)))
            if open_way:
                asset = self.assets.pick(rng, "Doorframe", lambda a: "Double" not in a.id)
            else:
                asset = self.assets.pick(rng, "Doorway", lambda a: "Double" not in a.id)
            top = round(min(asset.h, self.height - 0.2), 3)
            w0, x0, x1 = self.hole_x(idx, r0, off, width)
            w1, _, _ = self.hole_x(idx, r1, off, width)
            a, b = sorted((self.room_num(r0), self.room_num(r1)))
            self.doors.append({
                "id": f"door|{a}|{b}|{n_door}", "assetId": asset.id,
                "room0": f"room|{self.room_num(r0)}", "room1": f"room|{self.room_num(r1)}",
                "wall0": w0, "wall1": w1,
                "holePolygon": [v(x0, 0, 0), v(x1, top, 0)],
                "assetPosition": v((x0 + x1) / 2, top / 2, 0),
                "openable": not open_way, "openness": 1 if not open_way else 0,
            })
            for room in (r0, r1):
                rc = self.rooms[room]
                n = run_inward(r, room)
                p0 = run_point(r, off - 0.15)
                p1 = run_point(r, off + width + 0.15)
                q0 = (p0[0] + n[0] * DOOR_FREE, p0[1] + n[1] * DOOR_FREE)
                rc.keepout.append((min(p0[0], q0[0], p1[0]), min(p0[1], q0[1], p1[1]),
                                   max(p0[0], q0[0], p1[0]), max(p0[1], q0[1], p1[1])))
                mid = run_point(r, off + width / 2)
                rc.seeds.append((mid[0] + n[0] * 0.4, mid[1] + n[1] * 0.4))
                rc.door_zones.append(self.span_box(r, off, off + width, n))

    def span_box(self, r, s0, s1, n, depth=0.35):
        p0, p1 = run_point(r, s0), run_point(r, s1)
        q1 = (p1[0] + n[0] * depth, p1[1] + n[1] * depth)
        return (min(p0[0], q1[0]), min(p0[1], q1[1]), max(p0[0], q1[0]), max(p0[1], q1[1]))

    def build_windows(self):
        rng = self.rng
        h = self.height
        for k, rc in enumerate(self.rooms):
            ext = [idx for idx, r in enumerate(self.runs) if -1 in (r["a"], r["b"]) and k in (r["a"], r["b"])]
            ext.sort(key=lambda i: (-self.runs[i]["len"], i))
            if not ext:
                continue
            if rc.type == "Bathroom":
                count = 1 if rng.random() < 0.6 else 0
            elif rc.type == "LivingRoom":
                count = rng.choice([1, 2, 2, 3])
            else:
                count = rng.choice([1, 1, 2])
            picks = ext[:]
            rng.shuffle(picks)
            placed = 0
            for idx in picks * 2:
                if placed >= count:
                    break
                r = self.runs[idx]
                if rc.type == "Bathroom":
                    sill = round(rng.uniform(1.2, 1.4), 2)
                    pred = lambda a, r=r, sill=sill: a.d < 0.3 and a.h <= 0.95 and a.w <= r["len"] - 0.8 \
                        and sill + a.h <= h - 0.15
                else:
                    sill = round(rng.uniform(0.75, 1.0), 2)
                    pred = lambda a, r=r, sill=sill: a.d < 0.3 and a.w <= r["len"] - 0.8 and sill + a.h <= h - 0.15
                asset = self.assets.pick(rng, "Window", pred)
                if asset is None:
                    continue
                w = round(asset.w, 3)
                taken = [sp for (ri, sp) in self.door_spans + self.window_spans if ri == idx]
                ok = False
                for _ in range(10):
                    off = round(rng.uniform(0.4, r["len"] - w - 0.4), 2)
                    if all(off + w + 0.3 < a or off > b + 0.3 for a, b in taken):
                        ok = True
                        break
                if not ok:
                    continue
                self.window_spans.append((idx, (off, off + w)))
                w0, x0, x1 = self.hole_x(idx, k, off, w)
                w1, _, _ = self.hole_x(idx, "ext", off, w)
                y0, y1 = sill, round(sill + asset.h, 3)
                self.windows.append({
                    "id": f"window|{self.room_num(k)}|{len(self.windows)}", "assetId": asset.id,
                    "room0": f"room|{self.room_num(k)}", "room1": f"room|{self.room_num(k)}",
                    "wall0": w0, "wall1": w1,
                    "holePolygon": [v(x0, y0, 0), v(x1, y1, 0)],
                    "assetPosition": v((x0 + x1) / 2, (y0 + y1) / 2, 0),
                })
                n = run_inward(r, k)
                rc.windows.append((self.span_box(r, off - 0.05, off + w + 0.05, n, 0.5), sill))
                placed += 1


# ----------------------------------------------------------------------------
# furnishing


def furnish_living(rc, rng, want_dining):
    A = rc.h.assets
    sofa = rc.place_type_wall(rng, "Sofa", lambda a: a.d <= 1.25 and a.w <= 2.9, attempts=6, required=True)
    if sofa is None:
        return False
    n = normal_of_rot(sofa["rot"])
    u = (n[1], -n[0])
    # coffee table in front of the sofa
    ct = A.pick(rng, "CoffeeTable", lambda a: a.w <= sofa["asset"].w + 0.1)
    if ct is not None:
        off = sofa["asset"].d / 2 + rng.uniform(0.4, 0.5) + ct.d / 2
        rec = rc.record(ct, sofa["cx"] + n[0] * off, sofa["cz"] + n[1] * off, sofa["rot"])
        if rc.try_record(rec):
            # armchairs beside it, facing it
            for side in rng.sample([1, -1], 2):
                if rng.random() < 0.45:
                    ac = A.pick(rng, "ArmChair", lambda a: a.w <= 1.2)
                    if ac is None:
                        continue
                    o = ct.w / 2 + 0.45 + ac.d / 2
                    face = (-u[0] * side, -u[1] * side)
                    r2 = rc.record(ac, rec["cx"] + u[0] * side * o, rec["cz"] + u[1] * side * o,
                                   rot_of_normal(face))
                    rc.try_record(r2)
    # TV stand and TV on the wall opposite the sofa when possible
    tvs = A.pick(rng, "TVStand", lambda a: a.h <= 0.8)
    if tvs is not None and rng.random() < 0.92:
        opposite = [e for e in rc.edges if e["n"] == (-n[0], -n[1])]
        placed = None
        for e in opposite:
            a = e["a"]
            t = (sofa["cx"] - a[0]) * e["u"][0] + (sofa["cz"] - a[1]) * e["u"][1]
            if tvs.w / 2 <= t <= e["len"] - tvs.w / 2:
                rec = rc.at_wall(tvs, e, t)
                if rc.try_record(rec):
                    placed = rec
                    break
        if placed is None:
            placed = rc.place_wall(rng, tvs)
        if placed is not None:
            tv = A.pick(rng, "Television", lambda a: a.w <= tvs.w + 0.15 and a.d <= tvs.d and a.h <= 1.0)
            if tv is not None:
                add_child(rc, placed, tv, rng, centred=True)
    for _ in range(rng.choice([0, 1, 1, 2])):
        rc.place_type_wall(rng, "ArmChair", lambda a: a.w <= 1.2, tries=12)
    for _ in range(rng.choice([1, 1, 2])):
        rc.place_type_wall(rng, "SideTable", lambda a: a.w <= 0.8 and a.h <= 0.9, tries=12)
    for _ in range(rng.choice([1, 1, 2])):
        rc.place_type_wall(rng, "HousePlant", floor_plant, corner=True, tries=16)
    if rng.random() < 0.6:
        rc.place_type_wall(rng, "FloorLamp", None, corner=True, tries=12)
    if rng.random() < 0.5:
        rc.place_type_wall(rng, "ShelvingUnit", None, tries=12)
    if rng.random() < 0.25:
        rc.place_type_wall(rng, "Chair", None, corner=True, tries=8)
    if want_dining:
        return dining_set(rc, rng)
    return True


def floor_plant(a):
    return 0.45 <= a.h and max(a.w, a.d) <= 0.7


def dining_set(rc, rng):
    A = rc.h.assets
    for _ in range(4):
        table = A.pick(rng, "DiningTable", lambda a: a.w <= 2.0 and a.h <= 0.95)
        if table is None:
            return False
        rec = rc.place_free(rng, table, 0.75, tries=20)
        if rec is None:
            continue
        chair_t = A.pick(rng, "Chair", lambda a: a.w <= 0.55 and a.h <= 1.1)
        if chair_t is None:
            return True
        hx = rec["box"][2] - rec["cx"]
        hz = rec["box"][3] - rec["cz"]
        spots = []
        along_x = hx >= hz  # long side runs along x
        long_h, short_h = (hx, hz) if along_x else (hz, hx)
        per_side = 2 if long_h * 2 >= 1.4 else 1
        for side in (1, -1):
            for m in range(per_side):
                s = 0.0 if per_side == 1 else (-0.5 + m) * long_h
                if along_x:
                    spots.append((rec["cx"] + s, rec["cz"] + side * (hz + 0.08 + chair_t.d / 2), (0, -side)))
                else:
                    spots.append((rec["cx"] + side * (hx + 0.08 + chair_t.d / 2), rec["cz"] + s, (-side, 0)))
        if rng.random() < 0.5:
            for side in (1, -1):
                if along_x:
                    spots.append((rec["cx"] + side * (hx + 0.08 + chair_t.d / 2), rec["cz"], (-side, 0)))
                else:
                    spots.append((rec["cx"], rec["cz"] + side * (hz + 0.08 + chair_t.d / 2), (0, -side)))
        for (cx, cz, face) in spots:
            c = rc.record(chair_t, cx, cz, rot_of_normal(face))
            rc.try_record(c)
        return True
    return False


def furnish_kitchen(rc, rng, want_dining):
    A = rc.h.assets
    counters = [a for a in A.of("CounterTop") if "_I_" in a.id]
    first = None
    for _ in range(8):
        c = rng.choice([a for a in counters if a.w >= 1.2])
        first = rc.place_wall(rng, c, corner=True, tries=16)
        if first:
            break
    if first is None:
        first = rc.place_type_wall(rng, "CounterTop", lambda a: "_I_" in a.id, required=True)
    if first is None:
        return False
    recs = [first]
    # continue the counter run along the same wall, fridge at one end
    e, t = first["edge"], first["t"]
    fridge = A.pick(rng, "Fridge")
    sides = [1, -1]
    rng.shuffle(sides)
    fridge_rec = None
    for side in sides:
        if fridge_rec is None:
            ft = t + side * (first["asset"].w / 2 + 0.03 + fridge.w / 2)
            if fridge.w / 2 <= ft <= e["len"] - fridge.w / 2:
                r = rc.at_wall(fridge, e, ft)
                if rc.try_record(r):
                    fridge_rec = r
                    continue
        c2 = rng.choice(counters)
        ct = t + side * (first["asset"].w / 2 + 0.01 + c2.w / 2)
        if c2.w / 2 <= ct <= e["len"] - c2.w / 2 and rng.random() < 0.7:
            r = rc.at_wall(c2, e, ct)
            if rc.try_record(r):
                recs.append(r)
    if fridge_rec is None:
        fridge_rec = rc.place_type_wall(rng, "Fridge", corner=True, required=True)
        if fridge_rec is None:
            return False
    # a second counter run on another wall in most kitchens, a third in large ones
    for p_more in (0.75, 0.5 if rc.area >= 16 else 0.0):
        if rng.random() < p_more:
            c3 = rng.choice([a for a in counters if a.w >= 1.2])
            r = rc.place_wall(rng, c3, corner=True, tries=12, edges=[x for x in rc.edges if x is not e])
            if r:
                recs.append(r)
    longest = max(recs, key=lambda r: r["asset"].w)
    basin = A.pick(rng, "Sink", lambda a: a.h <= 0.25 and a.w <= longest["asset"].w - 0.2 and a.d <= 0.6)
    if basin is not None:
        add_child(rc, longest, basin, rng, centred=True)
    if rc.area >= 15 and rng.random() < 0.35:
        isl = A.pick(rng, "CounterTop", lambda a: "Island" in a.id and a.w <= 1.9)
        if isl is not None:
            rc.place_free(rng, isl, 0.9, tries=15)
    if rng.random() < 0.8:
        rc.place_type_wall(rng, "GarbageCan", None, corner=True, tries=12)
    if rng.random() < 0.15:
        rc.place_type_wall(rng, "WashingMachine", None, tries=8)
    if rng.random() < 0.3:
        rc.place_type_wall(rng, "HousePlant", floor_plant, corner=True, tries=8)
    if rng.random() < 0.3:
        rc.place_type_wall(rng, "Stool", None, tries=8)
    if want_dining:
        return dining_set(rc, rng)
    return True


def furnish_bedroom(rc, rng):
    A = rc.h.assets
    bed = None
    for _ in range(6):
        a = A.pick(rng, "Bed", lambda a: a.h <= 1.4 or rng.random() < 0.2)
        bed = rc.place_wall(rng, a, tries=16) if a is not None else None
        if bed:
            break
    if bed is None:
        bed = rc.place_type_wall(rng, "Bed", lambda a: a.h <= 1.4, required=True)
    if bed is None:
        return False
    e, t = bed["edge"], bed["t"]
    for side in (1, -1):
        if rng.random() < 0.75:
            st = A.pick(rng, "SideTable", lambda a: a.w <= 0.7 and a.h <= 0.8)
            if st is None:
                break
            tt = t + side * (bed["asset"].w / 2 + 0.05 + st.w / 2)
            if st.w / 2 <= tt <= e["len"] - st.w / 2:
                rc.try_record(rc.at_wall(st, e, tt))
    if rng.random() < 0.8:
        dresser = rc.place_type_wall(rng, "Dresser", None, tries=16)
        if dresser is not None and rng.random() < 0.3 and dresser["asset"].h <= 1.1:
            tv = A.pick(rng, "Television", lambda a: a.w <= dresser["asset"].w and a.d <= dresser["asset"].d
                        and a.h <= 0.9)
            if tv is not None:
                add_child(rc, dresser, tv, rng, centred=True)
    if rng.random() < 0.5:
        desk = rc.place_type_wall(rng, "Desk", lambda a: a.w <= 1.7, tries=16)
        if desk is not None:
            ch = A.pick(rng, "Chair", lambda a: a.w <= 0.65)
            if ch is not None:
                n = normal_of_rot(desk["rot"])
                off = desk["asset"].d / 2 + 0.05 + ch.d / 2
                rc.try_record(rc.record(ch, desk["cx"] + n[0] * off, desk["cz"] + n[1] * off, desk["rot"] + 180))
    if rng.random() < 0.2:
        rc.place_type_wall(rng, "ArmChair", lambda a: a.w <= 1.0, corner=True, tries=10)
    if rng.random() < 0.45:
        rc.place_type_wall(rng, "HousePlant", floor_plant, corner=True, tries=12)
    if rng.random() < 0.3:
        rc.place_type_wall(rng, "ShelvingUnit", None, tries=10)
    if rng.random() < 0.2:
        rc.place_type_wall(rng, "LaundryHamper", None, corner=True, tries=8)
    if rng.random() < 0.3:
        rc.place_type_wall(rng, "GarbageCan", None, corner=True, tries=8)
    if rng.random() < 0.25:
        rc.place_type_wall(rng, "FloorLamp", None, corner=True, tries=8)
    return True


def furnish_bathroom(rc, rng):
    A = rc.h.assets
    toilet = rc.place_type_wall(rng, "Toilet", None, tries=24, attempts=3, required=True)
    if toilet is None:
        return False
    sink = rc.place_type_wall(rng, "Sink", lambda a: a.h >= 0.6 and a.w <= 0.85, tries=24, attempts=4)
    if sink is not None and sink["asset"].h <= 1.1:
        sink["surface"] = True
    e, t = toilet["edge"], toilet["t"]
    hanger = A.pick(rng, "ToiletPaperHanger")
    for side in rng.sample([1, -1], 2) if hanger is not None else ():
        tt = t + side * (toilet["asset"].w / 2 + 0.2 + hanger.w / 2)
        if hanger.w / 2 <= tt <= e["len"] - hanger.w / 2:
            rec = rc.at_wall(hanger, e, tt)
            rec["y"] = 0.7
            if rc.try_record(rec):
                break
    if rng.random() < 0.6:
        rc.place_type_wall(rng, "GarbageCan", lambda a: a.w <= 0.45, corner=True, tries=10)
    if rng.random() < 0.35:
        rc.place_type_wall(rng, rng.choice(["Plunger", "ScrubBrush"]), None, corner=True, tries=8)
    if rng.random() < 0.25:
        rc.place_type_wall(rng, "HousePlant", lambda a: floor_plant(a) and a.w <= 0.45, corner=True, tries=8)
    if rng.random() < 0.7:
        hang(rc, rng, A.pick(rng, "Towel"), rng.uniform(1.2, 1.4))
    return True


def hang(rc, rng, asset, yc, tries=16):
    """A flat thing (painting, towel) on a wall at centre height yc, clear of doors,
    windows and tall furniture; it does not block walking (its bottom is above 0.88 m)."""
    if asset is None or yc - asset.h / 2 < 0.9:
        return None
    for e, t in rc.wall_spots(rng, asset.w + 0.1, tries=tries):
        rec = rc.at_wall(asset, e, t, gap=0.005)
        rec["y"] = yc
        rec["blocks"] = False
        zone = span_box_edge(e, t - asset.w / 2, t + asset.w / 2, 0.3)
        bottom = yc - asset.h / 2
        if not rc.inside(rec["box"]):
            continue
        if any(overlap(zone, d) for d in rc.door_zones) or any(overlap(zone, wb) for wb, _ in rc.windows):
            continue
        if any(overlap(zone, o["box"]) and (o["asset"].h > bottom - 0.05 or not o["blocks"]) for o in rc.objects):
            continue
        seen = rc.reach(rc.objects)
        if seen is None or not rc.near_reachable(seen, rec["box"]):
            continue
        rc.objects.append(rec)
        return rec
    return None


def add_child(rc, parent, asset, rng, centred=False, tries=12):
    """asset on top of parent, inside its top and clear of the other children."""
    pb = parent["box"]
    top = parent["y"] + parent["asset"].h / 2
    for attempt in range(tries):
        r = parent["rot"] if centred else (parent["rot"] + rng.choice([0, 90, 180, 270])) % 360
        hx, hz = half_extents(asset.w, asset.d, r)
        m = 0.02
        if pb[2] - pb[0] < 2 * (hx + m) or pb[3] - pb[1] < 2 * (hz + m):
            if centred:
                return None
            continue
        if centred and attempt == 0:
            # against the back: TVs and basins sit on the parent's centre line
            n = normal_of_rot(parent["rot"])
            back = (parent["asset"].d - asset.d) / 2 - m if asset.type == "Television" else 0.0
            cx, cz = parent["cx"] - n[0] * back, parent["cz"] - n[1] * back
        else:
            cx = rng.uniform(pb[0] + hx + m, pb[2] - hx - m)
            cz = rng.uniform(pb[1] + hz + m, pb[3] - hz - m)
        b = box(cx, cz, hx, hz)
        if any(overlap(b, c["box"], 0.02) for c in parent["children"]):
            continue
        rec = {"asset": asset, "cx": cx, "cz": cz, "rot": r, "y": top + asset.h / 2, "box": b,
               "blocks": False, "children": [], "room": rc.k}
        parent["children"].append(rec)
        return rec
    return None


def small_objects(house, rng, target):
    A = house.assets
    surfaces = []
    for rc in house.rooms:
        for o in rc.objects:
            t = o["asset"].type
            if t in SURFACES and o["asset"].h <= 1.1 and (t != "Sink" or o.get("surface")):
                surfaces.append((rc, o))
    if not surfaces:
        return 0
    placed = 0
    for _ in range(target * 12):
        if placed >= target:
            break
        rc, parent = rng.choices(surfaces, [max(0.05, (o["box"][2] - o["box"][0]) * (o["box"][3] - o["box"][1]))
                                             for _, o in surfaces])[0]
        t = rng.choice(SURFACES[parent["asset"].type])
        pw = parent["box"][2] - parent["box"][0]
        pd = parent["box"][3] - parent["box"][1]
        lim = min(pw, pd) - 0.06
        asset = A.pick(rng, t, lambda a: a.h <= 0.6 and max(a.w, a.d) <= min(0.6, lim)
                       and (t != "HousePlant" or max(a.w, a.d) <= 0.45))
        if asset is None:
            continue
        rec = add_child(rc, parent, asset, rng)
        if rec is None:
            continue
        seen = rc.reach(rc.objects)
        if seen is None or not rc.near_reachable(seen, rec["box"]):
            parent["children"].remove(rec)
            continue
        placed += 1
    return placed


def span_box_edge(e, s0, s1, depth):
    a, u, n = e["a"], e["u"], e["n"]
    p0 = (a[0] + u[0] * s0, a[1] + u[1] * s0)
    p1 = (a[0] + u[0] * s1 + n[0] * depth, a[1] + u[1] * s1 + n[1] * depth)
    return (min(p0[0], p1[0]), min(p0[1], p1[1]), max(p0[0], p1[0]), max(p0[1], p1[1]))



def furnish(house, rng):
    rooms = house.rooms
    kitchens = [rc for rc in rooms if rc.type == "Kitchen"]
    livings = [rc for rc in rooms if rc.type == "LivingRoom"]
    dining_in = None
    if rng.random() < 0.85:
        big_k = [rc for rc in kitchens if rc.area >= 14]
        big_l = [rc for rc in livings if rc.area >= 20]
        if big_k and (not big_l or rng.random() < 0.5):
            dining_in = big_k[0]
        elif big_l:
            dining_in = big_l[0]
    for rc in rooms:
        rc.build_raster()
        if rc.reach([]) is None:
            return False
    for rc in rooms:
        if rc.type == "LivingRoom":
            ok = furnish_living(rc, rng, rc is dining_in)
        elif rc.type == "Kitchen":
            ok = furnish_kitchen(rc, rng, rc is dining_in)
        elif rc.type == "Bedroom":
            ok = furnish_bedroom(rc, rng)
        else:
            ok = furnish_bathroom(rc, rng)
        if not ok:
            return False
        if rc.type != "Bathroom":
            for _ in range(rng.choice([0, 1, 1, 2])):
                hang(rc, rng, house.assets.pick(rng, "Painting"), rng.uniform(1.4, 1.7))
    house.small_count = small_objects(house, rng, rng.randint(8, 25))
    return house.small_count >= 8


def object_json(house, o, ids, small):
    k = o["room"]
    num = house.room_num(k)
    if small:
        oid = f"small|{num}|{ids[num]}"
    else:
        oid = f"{o['asset'].type}|{num}|{ids[num]}"
    ids[num] += 1
    out = {
        "assetId": o["asset"].id,
        "id": oid,
        "kinematic": not small and o["asset"].type not in ("Chair", "HousePlant", "GarbageCan"),
        "position": v(o["cx"], o["y"], o["cz"]),
        "rotation": v(0, o["rot"], 0),
        "layer": "Procedural0",
        "material": None,
    }
    if o["children"]:
        out["children"] = [object_json(house, c, ids, True) for c in o["children"]]
    return out


def house_json(house, hid, spec):
    plan = house.plan
    rooms = []
    for k, poly in enumerate(house.polys):
        rooms.append({
            "id": f"room|{house.room_num(k)}",
            "roomType": plan.types[k],
            "floorPolygon": [v(p[0] * G, 0, p[1] * G) for p in poly],
            "floorMaterial": {"name": {"Kitchen": "TexturesCom_WoodFine0050_1_seamless_S",
                                       "Bathroom": "BathroomTiles",
                                       "Bedroom": "OakWoodFloor"}.get(plan.types[k], "WalnutWoodFloor")},
            "ceilings": [],
            "children": [],
        })
    ids = {house.room_num(k): 0 for k in range(len(plan.types))}
    objects = []
    for rc in house.rooms:
        for o in rc.objects:
            objects.append(object_json(house, o, ids, False))
    living = next((rc for rc in house.rooms if rc.type == "LivingRoom"), house.rooms[0])
    start = living.seeds[0] if living.seeds else (living.bbox[0] + 1, living.bbox[1] + 1)
    return {
        "id": hid,
        "doors": house.doors,
        "metadata": {
            "agent": {"horizon": 30, "position": v(start[0], 0.95, start[1]),
                      "rotation": v(0, 90, 0), "standing": True},
            "roomSpecId": spec,
            "schema": "1.0.0",
            "warnings": {},
        },
        "objects": objects,
        "proceduralParameters": {
            "ceilingMaterial": {"name": "PureWhite"},
            "floorColliderThickness": 1.0,
            "lights": [],
            "receptacleHeight": 0.7,
            "reflections": [],
            "skyboxId": "SkyMountain",
        },
        "rooms": rooms,
        "walls": house.walls,
        "windows": house.windows,
    }


def hm3d_present(house):
    found = set()

    def visit(o):
        if o["asset"].type in HM3D_TYPES:
            found.add(HM3D_TYPES[o["asset"].type])
        for c in o["children"]:
            visit(c)

    for rc in house.rooms:
        for o in rc.objects:
            visit(o)
    return found


def make_house(assets, seed, index, n_rooms, want_l, door_width=(0.75, 1.0), max_attempts=400):
    for attempt in range(max_attempts):
        rng = random.Random(f"procthor-style/{seed}/{index}/{attempt}")
        plan = propose_plan(rng, n_rooms, want_l)
        if plan is None:
            continue
        plan = transformed(plan, rng)
        if outline_corners(plan) not in (4, 6):
            continue
        polys = [trace(plan, k) for k in range(len(plan.types))]
        if not room_dims_ok(plan, polys):
            continue
        has_l = any(len(p) == 6 for p in polys)
        if has_l != want_l:
            continue
        runs = runs_of(plan)
        doors = choose_doors(plan, runs, rng)
        if doors is None:
            continue
        height = round(rng.uniform(2.5, 3.0), 2)
        house = House(assets, rng, plan, runs, doors, height, door_width)
        house.build_structure()
        if len(house.doors) != len(doors):
            continue
        if not furnish(house, rng):
            continue
        if len(hm3d_present(house)) < 3:
            continue
        house.attempt = attempt
        return house
    raise RuntimeError(f"house {index}: no valid layout in {max_attempts} attempts")


def count_objects(house):
    floor = small = 0
    for rc in house.rooms:
        for o in rc.objects:
            floor += 1
            stack = list(o["children"])
            while stack:
                c = stack.pop()
                stack.extend(c["children"])
                if c["asset"].type not in NOT_SMALL:
                    small += 1
                else:
                    floor += 1
    return floor, small


def room_counts(n, rng):
    """n house sizes from 4..10 rooms (more small houses than large ones, like ProcTHOR-10K)."""
    sizes = list(range(4, 11))
    weights = [18, 18, 16, 14, 12, 11, 11]
    return [rng.choices(sizes, weights)[0] for _ in range(n)]


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--count", type=int, default=60, help="houses to write (default 60)")
    ap.add_argument("--seed", type=int, default=0, help="run seed (default 0); same seed, same file")
    ap.add_argument("--out", required=True, help="output .jsonl.gz (one house per line)")
    ap.add_argument("--asset-db", help="ProcTHOR asset-database.json (default: $PIGEON_PROCTHOR_ASSET_DB, "
                    "the procthor package, $VIRTUAL_ENV, then ./.venv)")
    ap.add_argument("--l-share", type=float, default=0.35,
                    help="share of houses with at least one L-shaped room (default 0.35)")
    ap.add_argument("--door-width", default="0.75,1.0", metavar="MIN,MAX",
                    help="door hole widths are drawn uniformly from MIN..MAX metres (default 0.75,1.0)")
    args = ap.parse_args(argv)
    if args.count < 1:
        ap.error("--count must be at least 1")
    try:
        door_width = tuple(float(x) for x in args.door_width.split(","))
    except ValueError:
        door_width = ()
    if len(door_width) != 2 or not 0.6 <= door_width[0] <= door_width[1] <= 1.5:
        ap.error("--door-width must be MIN,MAX with 0.6 <= MIN <= MAX <= 1.5")
    if not 0.0 <= args.l_share <= 1.0:
        ap.error("--l-share must be between 0 and 1")
    path = args.asset_db or locate_asset_db()
    assets = Assets(path)
    missing = [t for t in ("Bed", "Sofa", "Toilet", "Fridge", "Doorway", "Doorframe", "Window") if not assets.of(t)]
    if not assets.of("CounterTop", lambda a: "_I_" in a.id and a.w >= 1.2):
        missing.append("CounterTop (straight, at least 1.2 m)")
    if missing:
        sys.exit(f"{path}: no assets of type {', '.join(missing)}; is this ProcTHOR's asset database?")

    top = random.Random(f"procthor-style/{args.seed}")
    sizes = room_counts(args.count, top)
    n_l = round(args.l_share * args.count)
    l_houses = set(top.sample(range(args.count), n_l))

    buf = io.BytesIO()
    hist = {}
    floors, smalls, l_count = [], [], 0
    with gzip.GzipFile(fileobj=buf, mode="wb", mtime=0, filename="") as gz:
        for i in range(args.count):
            house = make_house(assets, args.seed, i, sizes[i], i in l_houses, door_width)
            hid = f"procthor-style-{args.seed}-{i}"
            doc = house_json(house, hid, f"procthor-style-{sizes[i]}-rooms")
            gz.write(json.dumps(doc, separators=(",", ":")).encode())
            gz.write(b"\n")
            hist[sizes[i]] = hist.get(sizes[i], 0) + 1
            f, s = count_objects(house)
            floors.append(f)
            smalls.append(s)
            l_count += any(len(p) == 6 for p in house.polys)
    tmp = args.out + ".tmp"
    with open(tmp, "wb") as f:
        f.write(buf.getvalue())
    os.replace(tmp, args.out)
    summary = {
        "out": args.out, "asset_db": path, "houses": args.count, "seed": args.seed,
        "rooms_per_house": {str(k): hist[k] for k in sorted(hist)},
        "houses_with_l_room": l_count,
        "objects_per_house": {"min": min(floors) + min(smalls), "mean": round(sum(floors + smalls) / args.count, 1),
                              "max": max(f + s for f, s in zip(floors, smalls))},
        "small_objects_per_house": {"min": min(smalls), "mean": round(sum(smalls) / args.count, 1),
                                    "max": max(smalls)},
    }
    print(json.dumps(summary, indent=2))


if __name__ == "__main__":
    main()
