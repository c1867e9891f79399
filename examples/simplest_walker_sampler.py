#!/usr/bin/env python3
"""A classic passive walker behind the safeswitch sampler protocol, version 1
(docs/sampler-protocol.md). Dependency-free: the standard library only.

The model is Garcia, Chatterjee, Ruina & Coleman's "simplest walking model" (J. Biomech. Eng.
120, 1998): a compass gait with a point-mass hip and infinitesimal feet walking down a slope
gamma, in the limit foot mass / hip mass -> 0. In units of leg length and sqrt(l/g), with theta
the stance leg's angle from the slope normal and phi the angle between the legs,

    theta'' = sin(theta - gamma)
    phi''   = sin(theta - gamma) + (theta'^2 - cos(theta - gamma)) sin(phi)

Heelstrike is phi = 2 theta with theta < 0 (the swing leg's scuffing near phi = 0 is ignored,
as in the paper); the impact swaps the legs:

    theta+ = -theta-,  theta'+ = cos(2 theta-) theta'-,
    phi+ = -2 theta-,  phi'+ = cos(2 theta-) (1 - cos(2 theta-)) theta'-.

Right after heelstrike phi and phi' are functions of (theta, theta'), so the stride map is
2-dimensional: z = (theta, theta') just after heelstrike, to the same one stride later (on the
wire in units of 0.01 rad, SCALE: the walker's basin is about 0.001 rad wide, and the SoS
programs are better conditioned on numbers of order one). It is
integrated here with classical RK4 (fixed step H), the heelstrike located by a secant search
on the length of the last RK4 step. A fall (the walker tips backwards, or no heelstrike within
T_MAX) is answered {"fell": reason}.

The primitives are the walker on two ramps: "ramp-9000" (gamma = 0.009000) and "ramp-9005"
(0.009005); a switching signal is the slope changing between strides.
The input w is unused (input_dim = 0).

Usage: safeswitch certify --sampler "python3 examples/simplest_walker_sampler.py" \
           --library examples/simplest-walker.toml --out walker.json
"""

import json
import math
import sys

PROTOCOL = 1
SLOPES = {"ramp-9000": 0.009000, "ramp-9005": 0.009005}
H = 0.01        # RK4 step (dimensionless time)
SCALE = 100.0   # z is (theta, theta') in units of 0.01 rad (and 0.01 rad per sqrt(l/g))
T_MAX = 10.0    # a stride takes about 3.8


def deriv(gamma, s):
    th, dth, ph, dph = s
    a = math.sin(th - gamma)
    return (dth, a, dph, a + (dth * dth - math.cos(th - gamma)) * math.sin(ph))


def rk4(gamma, s, h):
    k1 = deriv(gamma, s)
    k2 = deriv(gamma, [x + 0.5 * h * k for x, k in zip(s, k1)])
    k3 = deriv(gamma, [x + 0.5 * h * k for x, k in zip(s, k2)])
    k4 = deriv(gamma, [x + h * k for x, k in zip(s, k3)])
    return [x + h / 6.0 * (a + 2.0 * b + 2.0 * c + d) for x, a, b, c, d in zip(s, k1, k2, k3, k4)]


def strike(s):
    """phi - 2 theta: negative from the scuff to heelstrike, where it crosses zero upwards."""
    return s[2] - 2.0 * s[0]


def stride(gamma, z):
    th, dth = z
    c = math.cos(2.0 * th)
    s = [th, dth, 2.0 * th, (1.0 - c) * dth]
    t = 0.0
    while t < T_MAX:
        n = rk4(gamma, s, H)
        t += H
        if n[1] >= 0.0:
            return None, "fell backwards (the stance leg stopped before heelstrike)"
        if n[0] < -0.05 and strike(s) < 0.0 and strike(n) >= 0.0:
            # secant on the last step's length: strike(rk4(s, h)) = 0
            h0, g0, h1, g1 = 0.0, strike(s), H, strike(n)
            for _ in range(60):
                if g1 == g0:
                    break
                h2 = h1 - g1 * (h1 - h0) / (g1 - g0)
                h0, g0 = h1, g1
                h1 = h2
                g1 = strike(rk4(gamma, s, h1))
                if abs(g1) < 1e-15:
                    break
            m = rk4(gamma, s, h1)
            c = math.cos(2.0 * m[0])
            return [-m[0], c * m[1]], None
        s = n
    return None, "no heelstrike within %.0f time units" % T_MAX


def main():
    out = sys.stdout
    out.write(json.dumps({"protocol": PROTOCOL, "model": "simplest walking model (Garcia et al. 1998), RK4"}) + "\n")
    out.flush()
    for line in sys.stdin:
        if not line.strip():
            continue
        try:
            req = json.loads(line)
            gamma = SLOPES[req["primitive"]]
            z = req["z"]
            if len(z) != 2:
                raise ValueError("z needs 2 numbers")
        except (ValueError, KeyError, TypeError) as e:
            out.write(json.dumps({"error": "bad request %r: %s" % (line.strip()[:80], e)}) + "\n")
            out.flush()
            continue
        z_next, fell = stride(gamma, [x / SCALE for x in z])
        if fell is not None:
            out.write(json.dumps({"fell": fell}) + "\n")
        else:
            out.write(json.dumps({"z_next": [x * SCALE for x in z_next]}) + "\n")
        out.flush()


if __name__ == "__main__":
    main()
