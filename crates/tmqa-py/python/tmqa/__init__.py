"""tmqa from Python: textured mesh quality assessment (Nehmé et al., ACM TOG 2023).

The renderer, the distortions and the perceptual metric of the ``tmqa`` executable, built
from the same Rust crates, so that a score here equals ``tmqa score --json`` for the same
inputs::

    import tmqa
    metric = tmqa.Metric()                       # tmqa-fused, the CLI's default
    ref = tmqa.load_mesh("model.obj")
    dist = tmqa.distort(ref, lod=5, qp=10, tq=50)
    result = metric.score(ref, dist)
    print(result.score, result.mos, result.mos_label, dist.sizes["total_bytes"])

Heavy work (loading, rendering, distortion, inference) runs with the GIL released. A
``Metric`` is thread-safe: its calls may run from several threads at once; it keeps the last
reference it rendered (its renders and patch features), so scoring many stimuli of one
reference pays for the reference once. Errors raise :class:`TmqaError` subclasses whose
message is the CLI's and whose ``exit_code`` is the code the CLI exits with
(docs/bad-input.md).
"""

from __future__ import annotations

import json
import os
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Union

import numpy as np

from . import _native
from ._native import (
    BadInputError,
    DeviceError,
    ModelError,
    OutputError,
    TmqaError,
    UsageError,
)

__version__: str = _native.version

#: The render size the metric scores at (contract/tmqa_contract.json).
RENDER_WIDTH: int = _native.RENDER_WIDTH
RENDER_HEIGHT: int = _native.RENDER_HEIGHT
#: The side of a metric patch, in pixels.
PATCH_SIZE: int = _native.PATCH_SIZE

#: The embedded models (``tmqa score --model``); a model folder's path works too.
MODELS = ("tmqa-fused", "graphics-lpips", "lpips-alex")
#: Render modes (``tmqa render --mode``).
MODES = ("full", "shading", "albedo", "mask")

PathLike = Union[str, "os.PathLike[str]"]

__all__ = [
    "BadInputError",
    "DeviceError",
    "Material",
    "Mesh",
    "Metric",
    "ModelError",
    "OutputError",
    "Render",
    "Score",
    "TmqaError",
    "UsageError",
    "ViewResult",
    "characterize",
    "distort",
    "load_image",
    "load_mesh",
    "render",
]


def _array(buffer: bytes, dtype: type, columns: int) -> np.ndarray:
    """A read-only view of a native buffer as rows of ``columns``."""
    return np.frombuffer(buffer, dtype=dtype).reshape(-1, columns)


def _buffer(method: str, dtype: type, columns: int, doc: str) -> property:
    """A property of :class:`Mesh`: the native mesh's ``method`` buffer as a read-only
    array of ``columns``, made on first access."""

    def get(self: Mesh) -> np.ndarray:
        if method not in self._cache:
            self._cache[method] = _array(getattr(self._native, method)(), dtype, columns)
        return self._cache[method]

    return property(get, doc=doc)


@dataclass(frozen=True)
class Material:
    """A material: its name, diffuse colour and texture (H x W x 4 uint8 RGBA, or None)."""

    name: str
    diffuse: tuple[float, float, float]
    texture_path: Path | None
    texture: np.ndarray | None


class Mesh:
    """A textured triangle mesh as tmqa holds it: separate position, UV and normal index
    streams per triangle (as OBJ has them), optional linear vertex colours, and materials.

    Arrays are read-only numpy views made on first access. A mesh made by :func:`distort`
    also has ``sizes``: its row of the stimuli table (faces, vertices, ``mesh_bytes`` of the
    Draco bitstream, ``texture_bytes``, ``total_bytes``, the parameters).
    """

    def __init__(self, native: Any, name: str, sizes: dict[str, Any] | None = None):
        self._native = native
        self._cache: dict[str, Any] = {}
        #: The model name a stimulus made from this mesh starts with.
        self.name = name
        self.sizes = sizes

    def _get(self, key: str, make: Any) -> Any:
        if key not in self._cache:
            self._cache[key] = make()
        return self._cache[key]

    # Each a native buffer read once, as rows of float32 or uint32.
    vertices = _buffer("positions", np.float32, 3, "Positions, N x 3 float32.")
    colors = _buffer(
        "colors", np.float32, 3, "Linear RGB vertex colours, N x 3 float32 (0 rows when none)."
    )
    uvs = _buffer("uvs", np.float32, 2, "Texture coordinates, M x 2 float32.")
    normals = _buffer("normals", np.float32, 3, "Normals, K x 3 float32.")
    _triangles = _buffer(
        "triangles", np.uint32, 10, "Position, UV, normal indices (3 each) and material."
    )

    @property
    def faces(self) -> np.ndarray:
        """Each triangle's position indices (into :attr:`vertices`), F x 3 uint32."""
        return self._triangles[:, 0:3]

    @property
    def face_uvs(self) -> np.ndarray:
        """Each triangle's UV indices (into :attr:`uvs`), F x 3 uint32."""
        return self._triangles[:, 3:6]

    @property
    def face_normals(self) -> np.ndarray:
        """Each triangle's normal indices (into :attr:`normals`), F x 3 uint32."""
        return self._triangles[:, 6:9]

    @property
    def face_materials(self) -> np.ndarray:
        """Each triangle's material index (into :attr:`materials`), F uint32."""
        return self._triangles[:, 9]

    @property
    def materials(self) -> list[Material]:
        """The materials, with their textures as H x W x 4 uint8 arrays."""

        def make() -> list[Material]:
            out = []
            for name, diffuse, path, texture in self._native.materials():
                image = None
                if texture is not None:
                    width, height, data = texture
                    image = np.frombuffer(data, dtype=np.uint8).reshape(height, width, 4)
                out.append(Material(name, tuple(diffuse), Path(path) if path else None, image))
            return out

        return self._get("materials", make)

    @property
    def textures(self) -> list[np.ndarray]:
        """The textures of the materials that have one."""
        return [m.texture for m in self.materials if m.texture is not None]

    @property
    def source_files(self) -> list[Path]:
        """Every file the mesh was read from."""
        return [Path(p) for p in self._native.source_files()]

    def __repr__(self) -> str:
        return (
            f"<tmqa.Mesh {self.name!r}: {len(self.faces)} faces, {len(self.vertices)} vertices, "
            f"{len(self.materials)} materials>"
        )


# Union, not |: aliases are evaluated at import, and Python 3.9 has no | between classes.
MeshLike = Union[Mesh, PathLike]  # noqa: UP007


def load_mesh(path: PathLike, *, missing_texture_kd: bool = False) -> Mesh:
    """Loads an OBJ (with its MTL and textures) or glTF/GLB mesh; ``"builtin:pebble"`` is the
    built-in procedural model. With ``missing_texture_kd`` a material whose texture file is
    missing is rendered with its ``Kd`` colour instead of failing.

    Raises :class:`BadInputError` (exit code 3) for a missing, corrupt or inconsistent file.
    """
    text = os.fspath(path)
    native = _native.load_mesh(text, missing_texture_kd)
    return Mesh(native, Path(text).stem or "model")


def _mesh(mesh: MeshLike, **options: Any) -> Mesh:
    return mesh if isinstance(mesh, Mesh) else load_mesh(mesh, **options)


def load_image(path: PathLike) -> np.ndarray:
    """Reads a PNG or JPEG as an H x W x 4 uint8 RGBA array (opaque when it has no alpha)."""
    width, height, data = _native.load_image(os.fspath(path))
    return np.frombuffer(data, dtype=np.uint8).reshape(height, width, 4)


@dataclass(frozen=True)
class Render:
    """A render: ``image`` is H x W x 4 uint8, RGB as ``tmqa render`` writes it and alpha the
    object mask (255 object, 0 background); ``camera`` is the camera (normalisation of the
    reference, view, field of view, distance) as the render's JSON sidecar records it."""

    image: np.ndarray
    camera: dict[str, Any]


def render(
    mesh: MeshLike,
    *,
    reference: MeshLike | None = None,
    yaw: float = 0.0,
    pitch: float = 0.0,
    mode: str = "full",
    width: int = RENDER_WIDTH,
    height: int = RENDER_HEIGHT,
    msaa: int = 4,
) -> Render:
    """Renders ``mesh`` under the paper's viewing conditions (``tmqa render``).

    ``reference`` gives the camera and normalisation (so that a stimulus lines up pixel for
    pixel with its reference; default: the mesh itself); ``yaw``/``pitch`` turn the camera
    (degrees; yaw 0, pitch 0 is the main view); ``mode`` is one of :data:`MODES`; ``msaa`` is 4
    (the default, anti-aliased) or 1.
    """
    mesh = _mesh(mesh)
    ref = None if reference is None else _mesh(reference, missing_texture_kd=True)
    data, camera = _native.render(
        mesh._native,
        None if ref is None else ref._native,
        float(yaw),
        float(pitch),
        mode,
        int(width),
        int(height),
        int(msaa),
    )
    image = np.frombuffer(data, dtype=np.uint8).reshape(int(height), int(width), 4)
    return Render(image, json.loads(camera))


def distort(
    mesh: MeshLike,
    *,
    lod: int | None = None,
    qp: int | None = None,
    qt: int | None = None,
    ts: int | None = None,
    tq: int | None = None,
    name: str | None = None,
    output: PathLike | None = None,
    format: str = "obj",
) -> Mesh:
    """One stimulus of ``mesh`` (``tmqa distort``, paper section 3.3): simplified to level
    ``lod`` (1..10), positions and UVs quantized to ``qp``/``qt`` bits, the texture resampled
    to ``ts`` pixels and JPEG-compressed at quality ``tq``; a parameter left None is not
    applied.

    The stimulus is written (into ``output`` when given, as ``format`` "obj" or "glb"; else
    into a temporary folder) and read back, so that the returned mesh is what ``tmqa score``
    reads. Its ``sizes`` are its row of the stimuli table (``path`` is empty without
    ``output``). Raises :class:`UsageError` for a parameter out of range or a file already in
    ``output``.
    """
    mesh = _mesh(mesh)
    if format not in ("obj", "glb"):
        raise _usage(f'format {format!r}: use "obj" or "glb"')
    model = mesh.name if name is None else name
    native, record = _native.distort(
        mesh._native,
        model,
        lod,
        qp,
        qt,
        ts,
        tq,
        None if output is None else os.fspath(output),
        format == "glb",
    )
    sizes = json.loads(record)
    return Mesh(native, sizes["stimulus"], sizes)


def characterize(mesh: MeshLike) -> dict[str, Any]:
    """Content characterisation (``tmqa characterize``, paper section 3.2): ``si_geo``,
    ``si_col``, ``vac``, ``vertices``, ``faces``, ``texture_pixels``, ``textures``."""
    return json.loads(_native.characterize(_mesh(mesh)._native))


def _usage(message: str) -> UsageError:
    error = UsageError(message)
    error.exit_code = 2
    return error


@dataclass(frozen=True)
class ViewResult:
    """One view's part of a score: its distance (``score``: the fused measures with a fusion
    model, else ``patch_score``), the camera, the whole-render measures and baselines (when
    computed), and the patch map: each scored patch's top-left corner, object coverage and
    clipped distance."""

    score: float
    patch_score: float
    silhouette_score: float | None
    camera: dict[str, Any] | None
    measures: dict[str, Any] | None
    baselines: dict[str, Any] | None
    patch_x: np.ndarray
    patch_y: np.ndarray
    patch_coverage: np.ndarray
    patch_scores: np.ndarray

    def patch_map(self, width: int = RENDER_WIDTH, height: int = RENDER_HEIGHT) -> np.ndarray:
        """An H x W float array: at each pixel the mean score of the patches over it, NaN
        where no scored patch lies."""
        total = np.zeros((height, width))
        count = np.zeros((height, width))
        for x, y, s in zip(self.patch_x, self.patch_y, self.patch_scores):
            total[y : y + PATCH_SIZE, x : x + PATCH_SIZE] += s
            count[y : y + PATCH_SIZE, x : x + PATCH_SIZE] += 1
        with np.errstate(invalid="ignore", divide="ignore"):
            return np.where(count > 0, total / count, np.nan)


@dataclass(frozen=True)
class Score:
    """A score: ``score`` is the distance (0 identical, higher worse; mean over views),
    ``mos`` the predicted mean opinion score on the 1..5 impairment scale with its ITU-R
    BT.500 ``mos_label`` (None for a model with no MOS mapping), ``views`` the per-view
    results, ``model`` the model card, ``backend`` the inference backend, ``timings`` the
    seconds spent rendering, cutting patches and inferring."""

    score: float
    mos: float | None
    mos_label: str | None
    model: dict[str, Any]
    backend: str
    views: list[ViewResult]
    timings: dict[str, float]

    @property
    def baselines(self) -> list[dict[str, Any]] | None:
        """PSNR, SSIM and MS-SSIM per view, when computed (``metrics=True`` or a fused model)."""
        views = [v.baselines for v in self.views]
        return None if any(b is None for b in views) else views

    @property
    def patch_count(self) -> int:
        return sum(len(v.patch_scores) for v in self.views)

    @classmethod
    def _from_json(cls, text: str) -> Score:
        r = json.loads(text)
        views = [
            ViewResult(
                score=v["score"],
                patch_score=v["patch_score"],
                silhouette_score=v["silhouette_score"],
                camera=v["camera"],
                measures=v["measures"],
                baselines=v["baselines"],
                patch_x=np.asarray(v["patches"]["x"], dtype=np.int64),
                patch_y=np.asarray(v["patches"]["y"], dtype=np.int64),
                patch_coverage=np.asarray(v["patches"]["coverage"], dtype=np.float64),
                patch_scores=np.asarray(v["patches"]["score"], dtype=np.float32),
            )
            for v in r["views"]
        ]
        return cls(
            r["score"], r["mos"], r["mos_label"], r["model"], r["backend"], views, r["timings"]
        )


def _views(views: str | int) -> tuple[str, int]:
    if isinstance(views, bool):
        raise _usage(f"views {views!r}: use \"main\", \"auto\" or a number of views")
    if isinstance(views, int):
        return "around", views
    return views, 0


def _rgb(image: np.ndarray, what: str) -> np.ndarray:
    a = np.asarray(image)
    if a.dtype != np.uint8 or a.ndim != 3 or a.shape[2] not in (3, 4):
        raise _bad_input(f"{what}: an H x W x 3 or H x W x 4 uint8 array is needed, got {a.dtype} {a.shape}")
    return np.ascontiguousarray(a[:, :, :3])


def _bad_input(message: str) -> BadInputError:
    error = BadInputError(message)
    error.exit_code = 3
    return error


class Metric:
    """A perceptual metric: ``model`` is an embedded model (:data:`MODELS`; ``tmqa-fused`` is
    the CLI's default) or a folder exported by python/train, run on ``backend`` ``"auto"``
    (ONNX Runtime when its library is found, else tract), ``"ort"`` or ``"tract"``.

    The metric keeps the last reference it prepared (renders and patch features for one set
    of views), keyed by the reference :class:`Mesh` object (a path is loaded once and kept
    while its file is unchanged): scoring many stimuli of one reference renders it once.
    Calls may come from several threads; each runs with the GIL released.
    """

    def __init__(self, model: str | PathLike = "tmqa-fused", *, backend: str = "auto"):
        self._native = _native.Metric(os.fspath(model), backend)
        #: The model card: name, version, description, source, MOS mapping.
        self.model: dict[str, Any] = json.loads(self._native.model())
        #: The inference backend in use, and why ``auto`` fell back to tract (or None).
        self.backend: str = self._native.backend()
        self.backend_note: str | None = self._native.backend_note()
        self._reference: tuple[tuple[str, int, int], Mesh] | None = None

    def _reference_mesh(self, reference: MeshLike) -> Mesh:
        if isinstance(reference, Mesh):
            return reference
        text = os.fspath(reference)
        try:
            stat = os.stat(text)
            key = (os.path.abspath(text), stat.st_mtime_ns, stat.st_size)
        except OSError:
            key = (text, 0, 0)
        if self._reference is None or self._reference[0] != key:
            self._reference = (key, load_mesh(text))
        return self._reference[1]

    def score(
        self,
        reference: MeshLike,
        distorted: MeshLike,
        *,
        views: str | int = "main",
        metrics: bool = False,
        min_coverage: float | None = None,
    ) -> Score:
        """Scores ``distorted`` against ``reference`` (``tmqa score REF DIST``): both rendered
        with the reference's camera(s): ``views`` is ``"main"`` (the paper's), ``"auto"`` or a
        number of views around the model (4: the paper's view-independent score).
        ``metrics=True`` adds PSNR, SSIM, MS-SSIM and the whole-render measures
        (``--metrics``); ``min_coverage`` overrides the model's patch coverage threshold."""
        return self.score_many(
            reference, [distorted], views=views, metrics=metrics, min_coverage=min_coverage
        )[0]

    def score_many(
        self,
        reference: MeshLike,
        distorted: Iterable[MeshLike],
        *,
        views: str | int = "main",
        metrics: bool = False,
        min_coverage: float | None = None,
    ) -> list[Score]:
        """:meth:`score` for each of ``distorted`` (meshes or paths, read in parallel), in
        order: the reference is prepared once, the stimuli are scored on every core."""
        kind, count = _views(views)
        stimuli = [d._native if isinstance(d, Mesh) else os.fspath(d) for d in distorted]
        results = self._native.score_many(
            self._reference_mesh(reference)._native,
            stimuli,
            kind,
            count,
            metrics,
            min_coverage,
        )
        return [Score._from_json(r) for r in results]

    def score_images(
        self,
        reference: np.ndarray,
        distorted: np.ndarray,
        *,
        mask: np.ndarray | None = None,
        metrics: bool = False,
        min_coverage: float | None = None,
    ) -> Score:
        """Scores image ``distorted`` against image ``reference`` (``tmqa score --images``):
        H x W x 3 or x 4 uint8 arrays of one size (alpha ignored). ``mask`` is the object mask
        (H x W uint8, >= the mask threshold is object; default: the whole image). A fused
        model needs ``mask`` or meshes, as the CLI."""
        a, b = _rgb(reference, "reference"), _rgb(distorted, "distorted")
        if a.shape != b.shape:
            raise _bad_input(
                f"the reference is {a.shape[1]}x{a.shape[0]} but the distorted image is "
                f"{b.shape[1]}x{b.shape[0]}: images must have one size"
            )
        m = None
        if mask is not None:
            m = np.asarray(mask)
            if m.dtype != np.uint8 or m.shape != a.shape[:2]:
                raise _bad_input(
                    f"mask: an H x W uint8 array of the images' size {a.shape[:2]} is needed, "
                    f"got {m.dtype} {m.shape}"
                )
            m = np.ascontiguousarray(m).tobytes()
        height, width = a.shape[:2]
        text = self._native.score_images(
            a.tobytes(), b.tobytes(), width, height, m, metrics, min_coverage
        )
        return Score._from_json(text)

    def cache_info(self) -> dict[str, int]:
        """The reference cache's counts, as ``functools.lru_cache`` names them: ``hits``
        (scoring calls whose reference was already prepared) and ``misses`` (references
        rendered and prepared)."""
        hits, misses = self._native.cache_info()
        return {"hits": hits, "misses": misses}

    def clear_cache(self) -> None:
        """Forgets the prepared reference."""
        self._reference = None
        self._native.clear_cache()

    def __repr__(self) -> str:
        return f"<tmqa.Metric {self.model['name']} {self.model['version']} on {self.backend}>"
