"""A toy robot for the deploy tests: a box-shaped room with a bed in it,
seen by a small pinhole RGB-D camera (rays cast in pure Python). It moves as
it is told (0.25 m steps, 30 degree turns, blocked by walls and the bed),
and its "detector" sees the bed's pixels. Everything a real robot sends:
JPEG colour, 16-bit PNG depth in millimetres, the camera pose in its
odometry frame and detections as box + run lengths."""

import math
import struct

W, H = 80, 60
HFOV = math.radians(79.0)
FX = W / 2 / math.tan(HFOV / 2)
CAMERA = {"width": W, "height": H, "fx": FX, "fy": FX, "cx": W / 2, "cy": H / 2}
DEPTH_MIN, DEPTH_MAX = 0.5, 5.0
CAMERA_HEIGHT = 0.88
ROBOT = {
    "depth_camera": CAMERA,
    "depth_range": {"min_m": DEPTH_MIN, "max_m": DEPTH_MAX},
    "mount": {"height_m": CAMERA_HEIGHT},
    "steps": {"forward_m": 0.25, "turn_deg": 30.0, "tilt_deg": 30.0},
}
ROOM = (6.0, 5.0, 2.5)  # x, y extent and ceiling height
BED = ((4.2, 5.9), (3.2, 4.9), (0.0, 0.6))  # an axis-aligned box
COLOURS = {"wall": (180, 180, 175), "floor": (140, 100, 60), "ceiling": (230, 230, 230), "bed": (200, 30, 30)}
RADIUS = 0.2


def slab(o, d, lo, hi):
    """Entry and exit ray parameters of a box, or None."""
    t0, t1 = -math.inf, math.inf
    for k in range(3):
        if abs(d[k]) < 1e-12:
            if not lo[k] <= o[k] <= hi[k]:
                return None
            continue
        a, b = (lo[k] - o[k]) / d[k], (hi[k] - o[k]) / d[k]
        t0, t1 = max(t0, min(a, b)), min(t1, max(a, b))
    return (t0, t1) if t0 <= t1 else None


class ToyRobot:
    def __init__(self, x=1.0, y=1.0, yaw=0.0, confidence=0.5):
        """`confidence`: the detector's score for the bed (0.5: a suspect the
        agent asks its policy to confirm)."""
        self.x, self.y, self.yaw, self.pitch = x, y, yaw, 0.0
        self.confidence = confidence
        self.steps = 0

    def pose(self):
        return {"x": self.x, "y": self.y, "z": CAMERA_HEIGHT, "yaw": self.yaw, "pitch": self.pitch}

    def render(self):
        """(rgb bytes, depth in mm as uint16 list, bed mask as a set of pixels)."""
        cy, sy = math.cos(self.yaw), math.sin(self.yaw)
        cp, sp = math.cos(self.pitch), math.sin(self.pitch)
        fwd, right, down = (cy * cp, sy * cp, sp), (sy, -cy, 0.0), (cy * sp, sy * sp, -cp)
        o = (self.x, self.y, CAMERA_HEIGHT)
        rgb, depth, bed = bytearray(), [], set()
        for v in range(H):
            for u in range(W):
                a, b = (u + 0.5 - W / 2) / FX, (v + 0.5 - H / 2) / FX
                d = tuple(fwd[k] + right[k] * a + down[k] * b for k in range(3))
                exit_t = slab(o, d, (0, 0, 0), ROOM)[1]
                p = [o[k] + exit_t * d[k] for k in range(3)]
                what = "floor" if p[2] < 1e-6 else "ceiling" if p[2] > ROOM[2] - 1e-6 else "wall"
                t = exit_t
                hit = slab(o, d, tuple(r[0] for r in BED), tuple(r[1] for r in BED))
                if hit and 0 < hit[0] < t:
                    t, what = hit[0], "bed"
                rgb.extend(COLOURS[what])
                mm = int(round(t * 1000)) if DEPTH_MIN <= t <= DEPTH_MAX else 0
                depth.append(mm)
                if what == "bed" and mm:
                    bed.add((u, v))
        return bytes(rgb), depth, bed

    def observe(self):
        """What a robot posts: (rgb bytes, depth mm bytes, pose, detections)."""
        rgb, depth, bed = self.render()
        return rgb, struct.pack(f"<{len(depth)}H", *depth), self.pose(), detections_of(bed, confidence=self.confidence)

    def free(self, x, y):
        if not (RADIUS <= x <= ROOM[0] - RADIUS and RADIUS <= y <= ROOM[1] - RADIUS):
            return False
        (bx0, bx1), (by0, by1), _ = BED
        return not (bx0 - RADIUS <= x <= bx1 + RADIUS and by0 - RADIUS <= y <= by1 + RADIUS)

    def execute(self, action):
        self.steps += 1
        if action == "MOVE_FORWARD":
            x, y = self.x + 0.25 * math.cos(self.yaw), self.y + 0.25 * math.sin(self.yaw)
            if self.free(x, y):
                self.x, self.y = x, y
        elif action in ("TURN_LEFT", "TURN_RIGHT"):
            self.yaw += math.radians(30.0 if action == "TURN_LEFT" else -30.0)
        elif action in ("LOOK_UP", "LOOK_DOWN"):
            step = math.radians(30.0 if action == "LOOK_UP" else -30.0)
            self.pitch = max(-math.radians(60), min(math.radians(60), self.pitch + step))
        else:
            raise ValueError(f"unknown action {action!r}")

    def distance_to_bed(self):
        (bx0, bx1), (by0, by1), _ = BED
        dx = max(bx0 - self.x, 0, self.x - bx1)
        dy = max(by0 - self.y, 0, self.y - by1)
        return math.hypot(dx, dy)


def runs(bits):
    """Run lengths, off first (the step API's `rle`)."""
    out, on, n = [], False, 0
    for b in bits:
        if b != on:
            out.append(n)
            on, n = b, 0
        n += 1
    out.append(n)
    return out


def detections_of(pixels, category="bed", confidence=0.9):
    if not pixels:
        return []
    us, vs = [p[0] for p in pixels], [p[1] for p in pixels]
    x0, y0, x1, y1 = min(us), min(vs), max(us) + 1, max(vs) + 1
    bits = [(u, v) in pixels for v in range(y0, y1) for u in range(x0, x1)]
    return [{"category": category, "confidence": confidence, "box": [x0, y0, x1 - x0, y1 - y0], "rle": runs(bits)}]
