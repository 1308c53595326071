"""Type stubs of the octasplat package (defaults come from the bake's parameter model:
see ``octasplat.DEFAULTS``)."""

import os
from typing import Any, Callable, Dict, Iterator, List, Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

_Path = Union[str, os.PathLike]
_Vec3 = Sequence[float]
_Progress = Union[bool, Callable[[str, Optional[float], str], Any]]

DEFAULTS: Dict[str, Any]
NODE_DTYPE: np.dtype

class FormatError(OSError, ValueError): ...
class BakeError(OSError, ValueError): ...
class RenderError(RuntimeError): ...

def bake(
    points: npt.ArrayLike,
    *,
    out: _Path,
    normals: Optional[npt.ArrayLike] = ...,
    colors: Optional[npt.ArrayLike] = ...,
    intensity: Optional[npt.ArrayLike] = ...,
    classification: Optional[npt.ArrayLike] = ...,
    return_number: Optional[npt.ArrayLike] = ...,
    viewpoints: Optional[npt.ArrayLike] = ...,
    viewpoint: Optional[_Vec3] = ...,
    k: int = ...,
    orient: str = ...,
    flat: bool = ...,
    axes: str = ...,
    node_splats: int = ...,
    memory: Union[None, int, str] = ...,
    threads: Optional[int] = ...,
    name: str = ...,
    progress: _Progress = ...,
) -> Dict[str, Any]: ...
def bake_files(
    inputs: Union[_Path, Sequence[_Path]],
    *,
    out: _Path,
    format: Optional[str] = ...,
    viewpoint: Optional[_Vec3] = ...,
    k: int = ...,
    orient: str = ...,
    flat: bool = ...,
    axes: str = ...,
    node_splats: int = ...,
    memory: Union[None, int, str] = ...,
    threads: Optional[int] = ...,
    work: Optional[_Path] = ...,
    progress: _Progress = ...,
) -> Dict[str, Any]: ...

class File:
    path: str
    version: Tuple[int, int]
    levels: int
    node_count: int
    splat_count: int
    origin: Tuple[float, float, float]
    bounds: Tuple[Tuple[float, float, float], Tuple[float, float, float]]
    up: str
    up_vector: Optional[Tuple[float, float, float]]
    attributes: Dict[str, Tuple[np.dtype, int]]
    metadata: Dict[str, Any]
    metadata_text: str
    crs: List[Dict[str, Any]]
    def __init__(self, path: _Path) -> None: ...
    def __enter__(self) -> "File": ...
    def __exit__(self, *exc: Any) -> None: ...
    def close(self) -> None: ...
    @property
    def nodes(self) -> np.ndarray: ...
    def level_nodes(self, level: int = ...) -> List[int]: ...
    def read(
        self, level: int = ..., *, nodes: Optional[Sequence[int]] = ..., vertices: bool = ...
    ) -> Dict[str, np.ndarray]: ...
    def iter_nodes(
        self, level: Optional[int] = ..., *, vertices: bool = ...
    ) -> Iterator[Tuple[int, Dict[str, np.ndarray]]]: ...
    def raw(self, node: int) -> npt.NDArray[np.uint8]: ...
    def verify(self) -> None: ...

def open(path: _Path) -> File: ...
def render(
    path: _Path,
    *,
    eye: Optional[_Vec3] = ...,
    target: Optional[_Vec3] = ...,
    up: Optional[_Vec3] = ...,
    fov: Optional[float] = ...,
    size: Tuple[int, int] = ...,
    budget: Optional[int] = ...,
    level: Optional[int] = ...,
    color: Optional[str] = ...,
    background: Optional[Tuple[int, int, int]] = ...,
) -> npt.NDArray[np.uint8]: ...
