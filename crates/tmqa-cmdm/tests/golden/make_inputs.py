"""Writes the golden input pairs (coloured OFF, sRGB colours) of tests/golden.rs.

    python3 make_inputs.py            # in crates/tmqa-cmdm/tests/golden

Deterministic (its own LCG, no library randomness); see README.md for the MEPP2 run.
"""
import math

seed = 12345


def rnd():
    global seed
    seed = (seed * 6364136223846793005 + 1442695040888963407) % (1 << 64)
    return (seed >> 11) / float(1 << 53)


def colour(p):
    x, y, z = p
    return (0.5 + 0.4 * math.sin(3 * x + 0.5), 0.5 + 0.4 * math.cos(4 * y), 0.5 + 0.3 * math.sin(5 * z + 1))


def sphere(nu, nv):
    """A UV sphere with one vertex per pole."""
    vs = [(0.0, 1.0, 0.0)]
    for i in range(1, nv):
        th = math.pi * i / nv
        for j in range(nu):
            ph = 2 * math.pi * j / nu
            vs.append((math.sin(th) * math.cos(ph), math.cos(th), math.sin(th) * math.sin(ph)))
    vs.append((0.0, -1.0, 0.0))
    south = len(vs) - 1

    def ring(i, j):
        return 1 + (i - 1) * nu + (j % nu)

    fs = []
    for j in range(nu):
        fs.append((0, ring(1, j + 1), ring(1, j)))
        fs.append((south, ring(nv - 1, j), ring(nv - 1, j + 1)))
    for i in range(1, nv - 1):
        for j in range(nu):
            a, b, c, d = ring(i, j), ring(i, j + 1), ring(i + 1, j), ring(i + 1, j + 1)
            fs.append((a, b, c))
            fs.append((b, d, c))
    return vs, fs


def grid(n):
    """An open height field on [-1, 1]^2."""
    vs = []
    for i in range(n + 1):
        for j in range(n + 1):
            x, z = -1 + 2 * i / n, -1 + 2 * j / n
            vs.append((x, 0.2 * math.sin(2 * x) * math.cos(3 * z), z))
    fs = []
    for i in range(n):
        for j in range(n):
            a, b, c, d = i * (n + 1) + j, i * (n + 1) + j + 1, (i + 1) * (n + 1) + j, (i + 1) * (n + 1) + j + 1
            fs.append((a, b, d))
            fs.append((a, d, c))
    return vs, fs


def clamp(c):
    return tuple(min(1.0, max(0.0, x)) for x in c)


def write(name, vs, cols, fs):
    with open(name, "w") as f:
        f.write(f"COFF\n{len(vs)} {len(fs)} 0\n")
        for v, c in zip(vs, cols):
            f.write(" ".join(f"{x:.6f}" for x in v + c) + "\n")
        for a, b, c in fs:
            f.write(f"3 {a} {b} {c}\n")


# 1. Same connectivity: geometry noise and colour noise.
vs, fs = sphere(24, 12)
cols = [colour(v) for v in vs]
write("noise_reference.off", vs, cols, fs)
write(
    "noise_distorted.off",
    [tuple(x + 0.02 * (rnd() - 0.5) for x in v) for v in vs],
    [clamp(tuple(x + 0.1 * (rnd() - 0.5) for x in c)) for c in cols],
    fs,
)

# 2. Different tessellations of one coloured sphere, the coarse one a little darker.
vs2, fs2 = sphere(16, 8)
write("retess_reference.off", vs, cols, fs)
write("retess_distorted.off", vs2, [tuple(0.9 * x for x in colour(v)) for v in vs2], fs2)

# 3. An open surface; the distorted one has a fin on an interior edge (a non-manifold edge
#    MEPP2 splits by copying vertices) and a zero-area triangle (NaN normal), and a shifted hue.
vs, fs = grid(10)
cols = [colour(v) for v in vs]
write("open_reference.off", vs, cols, fs)
a, d = fs[60][0], fs[60][2]
vsd = [(x, y + 0.01 * math.sin(7 * x + 3 * z), z) for x, y, z in vs]
pa, pd = vsd[a], vsd[d]
vsd.append(((pa[0] + pd[0]) / 2, 0.3, (pa[2] + pd[2]) / 2))
fsd = fs + [(a, d, len(vsd) - 1)]
# Collapse vertex 30 onto its neighbour 31: the triangles between them lose their area.
vsd[30] = vsd[31]
colsd = [clamp((c[1], c[0], c[2])) for c in cols] + [(0.9, 0.1, 0.1)]
write("open_distorted.off", vsd, colsd, fsd)
