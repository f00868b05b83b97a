"""Type stubs of the native module (crates/tmqa-py/src/lib.rs). Use the `tmqa` package's
functions, which wrap these in numpy arrays and result objects."""

from collections.abc import Sequence

version: str
RENDER_WIDTH: int
RENDER_HEIGHT: int
PATCH_SIZE: int

class TmqaError(Exception):
    exit_code: int

class UsageError(TmqaError): ...
class BadInputError(TmqaError): ...
class ModelError(TmqaError): ...
class DeviceError(TmqaError): ...
class OutputError(TmqaError): ...

class Mesh:
    def positions(self) -> bytes: ...
    def colors(self) -> bytes: ...
    def uvs(self) -> bytes: ...
    def normals(self) -> bytes: ...
    def triangles(self) -> bytes: ...
    def materials(
        self,
    ) -> list[tuple[str, list[float], str | None, tuple[int, int, bytes] | None]]: ...
    def source_files(self) -> list[str]: ...

def load_mesh(path: str, missing_texture_kd: bool = False) -> Mesh: ...
def load_image(path: str) -> tuple[int, int, bytes]: ...
def render(
    mesh: Mesh,
    reference: Mesh | None,
    yaw: float,
    pitch: float,
    mode: str,
    width: int,
    height: int,
    msaa: int,
) -> tuple[bytes, str]: ...
def distort(
    mesh: Mesh,
    model: str,
    lod: int | None,
    qp: int | None,
    qt: int | None,
    ts: int | None,
    tq: int | None,
    output: str | None,
    glb: bool,
) -> tuple[Mesh, str]: ...
def characterize(mesh: Mesh) -> str: ...

class Metric:
    def __init__(self, model: str, backend: str) -> None: ...
    def model(self) -> str: ...
    def backend(self) -> str: ...
    def backend_note(self) -> str | None: ...
    def clear_cache(self) -> None: ...
    def score_many(
        self,
        reference: Mesh,
        stimuli: Sequence[Mesh | str],
        views: str,
        view_count: int,
        with_measures: bool,
        min_coverage: float | None,
    ) -> list[str]: ...
    def score_images(
        self,
        reference: bytes,
        distorted: bytes,
        width: int,
        height: int,
        mask: bytes | None,
        with_measures: bool,
        min_coverage: float | None,
    ) -> str: ...
