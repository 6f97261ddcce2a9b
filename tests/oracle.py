"""Eq. (2) by hand from a 2-phalanx design's JSON, independent of the package: a second computation for tests."""
import math


def coupler_point(d: dict, theta2: float) -> tuple[float, float] | None:
    """A = the crank's tip, where the circles |OA| = a (about O) and |AB| = b (about B) meet, on the side of O→B that
    the assembly mode names; None where they do not meet (the four-bar cannot close)."""
    l1, a, b, c, psi = (d[k] for k in ("proximal_length", "crank_length", "coupler_length", "output_length",
                                       "output_angle"))
    Bx, By = l1 + c * math.cos(theta2 - psi), c * math.sin(theta2 - psi)
    D = math.hypot(Bx, By)
    x = (a * a - b * b + D * D) / (2 * D)  # along O→B
    if a * a - x * x < 0:
        return None
    y = math.sqrt(a * a - x * x) * (1 if d["assembly_mode"] == "left" else -1)  # left of O→B
    return (x * Bx - y * By) / D, (x * By + y * Bx) / D


def ratio(d: dict, theta2: float) -> float:
    """R of eq. (3): −r2/r1, or −h/(h + l1) with h where the coupler line AB meets the line OO1."""
    if d["transmission"] == "tendon":
        return -d["distal_pulley_radius"] / d["proximal_pulley_radius"]
    l1, c, psi = d["proximal_length"], d["output_length"], d["output_angle"]
    Ax, Ay = coupler_point(d, theta2)
    Bx, By = l1 + c * math.cos(theta2 - psi), c * math.sin(theta2 - psi)
    h = Ax - Ay * (Bx - Ax) / (By - Ay) - l1  # the coupler line at y = 0, measured from O1
    return -h / (h + l1)


def eq2(d: dict, k1: float, k2: float, theta2: float) -> tuple[float, float]:
    """(f1, f2) of eq. (2) as printed, with T2 = −ks (θ2 − θ2₀)."""
    R, Ta, l1 = ratio(d, theta2), d["actuation_torque"], d["proximal_length"]
    T2 = -d["spring_stiffness"] * (theta2 - d["spring_neutral_angle"])
    c = math.cos(theta2)
    return (((k2 * (1 + R) + R * l1 * c) * Ta - (k2 + l1 * c) * T2) / (k1 * k2), (-R * Ta + T2) / k2)
