"""Writes a denser copy of an OBJ for the 1M-face pair of issue 23: every triangle cut into
N x N smaller ones (default 3: the 100k-face smithsonian scan becomes 900k faces, 4 gives
1.6M), so that the object, its views and its texture stay those of the source (what
make_big_obj.py's side-by-side copies cannot give: they are too thin in the main view for a
64x64 patch to be 65 % object).

Points on an edge are computed from the edge's two ends in index order, so the two faces
beside an edge share them exactly (no cracks, and the loader welds them); positions, UVs and
normals are interpolated alike (normals renormalised). Needs a source whose corners use one
index for v, vt and vn (the scan's do); its mtllib, usemtl and texture are kept (the MTL and
texture are linked beside the output).

    python3 bench/speed/make_dense_obj.py SOURCE.obj OUT.obj [N=3]
"""

import math
import os
import sys

from make_big_obj import link_beside


def lerp(a, b, t):
    return [x + (y - x) * t for x, y in zip(a, b)]


def main() -> None:
    source, out = sys.argv[1], sys.argv[2]
    n = int(sys.argv[3]) if len(sys.argv) > 3 else 3
    header, positions, uvs, normals, faces = [], [], [], [], []
    with open(source) as f:
        for line in f:
            kind, _, rest = line.strip().partition(" ")
            if kind == "v":
                positions.append([float(x) for x in rest.split()[:3]])
            elif kind == "vt":
                uvs.append([float(x) for x in rest.split()[:2]])
            elif kind == "vn":
                normals.append([float(x) for x in rest.split()[:3]])
            elif kind == "f":
                corners = [c.split("/") for c in rest.split()]
                if len(corners) != 3 or any(len(set(c)) != 1 or len(c) != 3 for c in corners):
                    sys.exit(f"{source}: a face is not a triangle with one index for v/vt/vn: {line.strip()}")
                faces.append([int(c[0]) - 1 for c in corners])
            elif kind in ("mtllib", "usemtl", "o", "g"):
                header.append(line.strip())
    if sum(h.startswith("usemtl") for h in header) > 1:
        sys.exit(f"{source}: more than one usemtl: only single-material sources are supported")
    vertices = [(p, t, nn) for p, t, nn in zip(positions, uvs, normals)]
    edge_points = {}

    def new_vertex(vertex):
        p, t, nn = vertex
        length = math.sqrt(sum(x * x for x in nn)) or 1.0
        vertices.append((p, t, [x / length for x in nn]))
        return len(vertices) - 1

    def mix(weights):
        return tuple([sum(w * vertices[i][k][d] for i, w in weights) for d in range(len(vertices[weights[0][0]][k]))]
                     for k in range(3))

    def point(face, a, b):
        """The grid point a/n of the way to the face's second corner and b/n to its third."""
        c = n - a - b
        bary = {face[0]: c, face[1]: a, face[2]: b}
        nonzero = sorted(i for i, w in bary.items() if w)
        if len(nonzero) == 1:
            return nonzero[0]
        if len(nonzero) == 2:
            low, high = nonzero
            key = (low, high, bary[high])
            if key not in edge_points:
                t = bary[high] / n
                edge_points[key] = new_vertex(tuple(lerp(vertices[low][k], vertices[high][k], t) for k in range(3)))
            return edge_points[key]
        return new_vertex(mix([(i, w / n) for i, w in bary.items()]))

    out_faces = []
    for face in faces:
        grid = {(a, b): point(face, a, b) for a in range(n + 1) for b in range(n + 1 - a)}
        for a in range(n):
            for b in range(n - a):
                out_faces.append((grid[(a, b)], grid[(a + 1, b)], grid[(a, b + 1)]))
                if a + b < n - 1:
                    out_faces.append((grid[(a + 1, b)], grid[(a + 1, b + 1)], grid[(a, b + 1)]))
    with open(out, "w") as f:
        f.write(f"# {os.path.basename(source)} with every triangle cut into {n}x{n} (bench/speed/make_dense_obj.py)\n")
        f.write("\n".join(h for h in header if h.startswith("mtllib")) + "\n")
        for p, _, _ in vertices:
            f.write("v {:.7g} {:.7g} {:.7g}\n".format(*p))
        for _, t, _ in vertices:
            f.write("vt {:.7g} {:.7g}\n".format(*t))
        for _, _, nn in vertices:
            f.write("vn {:.7g} {:.7g} {:.7g}\n".format(*nn))
        f.write("\n".join(h for h in header if not h.startswith("mtllib")) + "\n")
        for face in out_faces:
            f.write("f " + " ".join(f"{i + 1}/{i + 1}/{i + 1}" for i in face) + "\n")
    link_beside(source, out)
    print(f"{out}: {len(out_faces)} faces, {len(vertices)} vertices")


if __name__ == "__main__":
    main()
