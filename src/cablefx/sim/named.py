"""MuJoCo arrays addressed by element name, in the spirit of dm_control's ``physics.named``.

``scene.named.qpos["j1"]`` reads the first robot joint's angle, ``scene.named.xpos["clamp"]``
the clamp body's world position, ``scene.named.sensordata["cable_force"]`` a sensor; assigning
(``scene.named.qpos["j1"] = 0.3``) writes into ``scene.data``. Reads are copies, so a caller
never holds a view that the next ``mj_step`` changes under it. Hot loops take the integer
addresses once (``scene.named.qpos.index(["j1", "j2"])``) and index ``scene.data`` with them.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import mujoco
import numpy as np

from cablefx.config.errors import ConfigError

_OBJ = mujoco.mjtObj
# MuJoCo joint types → (qpos width, dof width): free, ball, slide, hinge.
_JOINT_WIDTH = {0: (7, 6), 1: (4, 3), 2: (1, 1), 3: (1, 1)}


class NamedArray:
    """One field of ``MjData`` addressed by the names of one kind of element.

    Parameters
    ----------
    model : mujoco.MjModel
    data : mujoco.MjData
    field : str
        The ``MjData`` attribute, e.g. ``"qpos"``.
    objtype : mujoco.mjtObj
        Element kind whose names address it (joint, body, site, sensor, actuator).
    start, width : ndarray of int, shape (n_elements,)
        Per element (by id): first flat index into the field and number of values.
    """

    def __init__(self, model, data, field: str, objtype, start: np.ndarray, width: np.ndarray):
        self._model, self._data, self.field, self._objtype = model, data, field, objtype
        self._start, self._width = np.asarray(start, int), np.asarray(width, int)

    def _flat(self) -> np.ndarray:
        return getattr(self._data, self.field).reshape(-1)

    def names(self) -> tuple[str, ...]:
        """Names of the elements that address this field (unnamed ones left out)."""
        out = (mujoco.mj_id2name(self._model, self._objtype, i) for i in range(len(self._start)))
        return tuple(n for n in out if n)

    def _id(self, name: str) -> int:
        i = mujoco.mj_name2id(self._model, self._objtype, name) if isinstance(name, str) else -1
        if i < 0 or self._start[i] < 0:
            valid = ", ".join(self.names())
            raise ConfigError(f"{self.field} has no element named {name!r}; valid names: {valid}")
        return i

    def index(self, names: str | Sequence[str]) -> np.ndarray:
        """Flat indices into ``data.<field>`` of ``names``, in order.

        Parameters
        ----------
        names : str or sequence of str

        Returns
        -------
        ndarray of int, shape (total width,)
            E.g. 6 indices for six hinge joints, 3 for one body's ``xpos``.
        """
        ids = [self._id(names)] if isinstance(names, str) else [self._id(n) for n in names]
        return np.concatenate(
            [np.arange(self._start[i], self._start[i] + self._width[i]) for i in ids]
        ).astype(np.intp)

    def __getitem__(self, names: str | Sequence[str]) -> Any:
        """A copy: float for a one-value element, (width,) for one name, (n, width) or (n,)."""
        flat = self._flat()
        if isinstance(names, str):
            vals = flat[self.index(names)].copy()
            return float(vals[0]) if vals.size == 1 else vals
        rows = [flat[self.index(n)] for n in names]
        if len({r.size for r in rows}) > 1:
            raise ConfigError(
                f"{self.field}: {list(names)} have different widths; read them one by one"
                " (or take index(names))"
            )
        out = np.array(rows, dtype=float)
        return out[:, 0] if out.ndim == 2 and out.shape[1] == 1 else out

    def __setitem__(self, names: str | Sequence[str], value: Any) -> None:
        idx = self.index(names)
        vals = np.asarray(value, dtype=float).reshape(-1)
        if vals.size not in (1, idx.size):
            raise ConfigError(f"{self.field}[{names!r}] takes {idx.size} values, got {vals.size}")
        self._flat()[idx] = vals


class NamedData:
    """The named fields of one scene; ``Scene.named`` is one of these.

    Attributes
    ----------
    qpos : NamedArray
        Joint positions by joint name, rad or m (free joints 7 values: position, quaternion).
    qvel, qfrc_actuator : NamedArray
        Joint velocities (rad/s, m/s) and actuator forces (N·m, N) by joint name.
    xpos, xmat, xquat : NamedArray
        Body world positions (m), rotations (9, row-major), quaternions (w, x, y, z).
    site_xpos, site_xmat : NamedArray
        The same for sites.
    sensordata : NamedArray
        Sensor readings by sensor name, in the sensor's frame and units.
    ctrl : NamedArray
        Actuator controls by actuator name.
    """

    def __init__(self, model, data) -> None:
        m = model
        q_w = np.array([_JOINT_WIDTH[int(t)][0] for t in m.jnt_type], int)
        d_w = np.array([_JOINT_WIDTH[int(t)][1] for t in m.jnt_type], int)

        def make(field: str, obj, start, width) -> NamedArray:
            return NamedArray(m, data, field, obj, start, width)

        nb, ns = m.nbody, m.nsite
        self.qpos = make("qpos", _OBJ.mjOBJ_JOINT, m.jnt_qposadr, q_w)
        self.qvel = make("qvel", _OBJ.mjOBJ_JOINT, m.jnt_dofadr, d_w)
        self.qfrc_actuator = make("qfrc_actuator", _OBJ.mjOBJ_JOINT, m.jnt_dofadr, d_w)
        self.xpos = make("xpos", _OBJ.mjOBJ_BODY, 3 * np.arange(nb), np.full(nb, 3))
        self.xmat = make("xmat", _OBJ.mjOBJ_BODY, 9 * np.arange(nb), np.full(nb, 9))
        self.xquat = make("xquat", _OBJ.mjOBJ_BODY, 4 * np.arange(nb), np.full(nb, 4))
        self.site_xpos = make("site_xpos", _OBJ.mjOBJ_SITE, 3 * np.arange(ns), np.full(ns, 3))
        self.site_xmat = make("site_xmat", _OBJ.mjOBJ_SITE, 9 * np.arange(ns), np.full(ns, 9))
        self.sensordata = make("sensordata", _OBJ.mjOBJ_SENSOR, m.sensor_adr, m.sensor_dim)
        self.ctrl = make("ctrl", _OBJ.mjOBJ_ACTUATOR, np.arange(m.nu), np.ones(m.nu, int))
