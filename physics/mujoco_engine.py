"""The MuJoCo adapter of the rig: one model and data of the tractor-trailer.

The runtime adapter only: the start primitives (:func:`physics.start.place` calls them) and
the loop's calls; :mod:`physics.mujoco_world` builds the model and reads it back
(``docs/mujoco.md`` says why each step is what it is). A step is ``mj_step2`` then
``mj_step1``, so that ``mjData`` describes the state *after* the step (a plain ``mj_step``
leaves ``xpos`` / ``xmat`` one step old) and the controls set by
:meth:`MuJoCoEngine.command` (rate-limited there: MuJoCo's position actuator has no rate
limit) enter the next ``mj_step2``.

With the rig's tyre contact (``RigSettings.tyre``) the wheel-floor contacts are
frictionless (``condim`` 1) and the adapter samples and applies for
:mod:`physics.tyre_contact`: :meth:`MuJoCoEngine.tyre_sample` and
:meth:`MuJoCoEngine.tyre_apply` (``xfrc_applied`` of each carrier body).
"""

from __future__ import annotations

import functools
import math
import operator
import struct
from math import sqrt
from pathlib import Path
from typing import Any, ClassVar

import mujoco
import numpy as np

from kinematic.params import VehicleParams
from physics import mujoco_world
from physics.engine import check_read_back
from physics.rig import WHEELS, Pose, RigSettings, StartState, VehicleBuild, wrap_angle
from physics.settings import MuJoCoSettings

__all__ = ["BRAKE_TORQUE", "MuJoCoEngine"]

BRAKE_TORQUE = 1e5  # N m: frictionloss of every wheel spin and the hitch's yaw, braked
_new_pose = tuple.__new__  # Pose(*values) without the NamedTuple's Python-level __new__


#: What tyre_sample reads of mjData per carrier body, by array: (its row length, the
#: indices in the row): the x axis (xmat r_00, r_10), the centre of mass (xipos, for
#: tyre_apply's moments) and the velocity (cvel's w_x, w_y, w_z, v_x, v_y).
_CARRIER_READ = {"xmat": (9, (0, 3)), "xipos": (3, (0, 1, 2)), "cvel": (6, (0, 1, 2, 3, 4))}


#: One carrier's (force, torque) row of ``xfrc_applied``, packed into mjData's bytes.
_XFRC_ROW = struct.Struct("6d")


def _load_rows(wheels: list[int], addresses: list[int]) -> tuple[list, Any]:
    """``(wheel, efc row)`` of each contact on a wheel that has a constraint row, in the
    list's order (each contact's wheel, -1: none, and efc address, -1: no row); and, if
    every wheel has exactly one, an itemgetter of their rows in WHEELS order (else None).

    With one row per wheel a wheel's load is that row's force: the sum over its rows
    would only add it to 0.0, which can turn a -0.0 into 0.0, and the tyre treats both as
    no load (:meth:`physics.tyre_contact.TyreForces.forces` tests ``F_z <= 0``).
    """
    rows = [(w, a) for w, a in zip(wheels, addresses, strict=True) if w >= 0 and a >= 0]
    by_wheel = sorted(rows)
    if [w for w, _ in by_wheel] != list(range(len(WHEELS))):
        return rows, None
    return rows, operator.itemgetter(*(a for _, a in by_wheel))


def _gather(fields: list[tuple[int, str]]) -> struct.Struct:
    """The :class:`struct.Struct` that reads the fields ``(byte offset, struct code)``,
    ascending and not overlapping, of one buffer, skipping the bytes between them."""
    out, end = ["="], 0
    for offset, code in fields:
        if offset < end:
            raise RuntimeError("internal error: the fields to read overlap or are unordered")
        if offset > end:
            out.append(f"{offset - end}x")
        out.append(code)
        end = offset + struct.calcsize("=" + code)
    return struct.Struct("".join(out))


def _reader(view: np.ndarray, groups: dict[str, list[int]]) -> tuple[Any, dict[str, slice]]:
    """``unpack_from`` of one :class:`struct.Struct` that reads the float64s of ``view``
    at the indices of every group (pad bytes between them), and each group's slice of
    the tuple it returns.

    The tuple is in memory order; each group's indices must be ascending and no group's
    may fall between another's (each group here is one mjData array), so that each group
    is one slice, in its own order. One call of C reads them all, as plain floats.
    """
    at = sorted((i, name) for name, indices in groups.items() for i in indices)
    names = [name for _, name in at]
    slices = {}
    for name, indices in groups.items():
        first, n = names.index(name), len(indices)
        if indices != sorted(indices) or names[first : first + n] != [name] * n:
            raise RuntimeError(f"internal error: the read of {name} is not one ordered span")
        slices[name] = slice(first, first + n)
    read = _gather([(8 * i, "d") for i, _ in at]).unpack_from
    return functools.partial(read, view), slices


def _buffer_view(d: mujoco.MjData, first: str, last: str) -> tuple[np.ndarray, Any]:
    """One flat float64 view of mjData's arrays from ``first`` to the end of ``last``, and
    ``at(name, i)``: the index in it of element ``i`` of the flat array ``name``.

    MuJoCo allocates every array of mjData's main buffer in one block ("all pointers point
    in it", ``mjData.buffer`` in mjdata.h), so the arrays between two of them are one span
    of memory; one read of it (:func:`_reader`) takes several arrays at the price of one
    call. Each array ``at`` names is checked to lie inside the span, at a whole number of
    float64s.
    """
    start = getattr(d, first).ctypes.data
    end_array = getattr(d, last)
    n = (end_array.ctypes.data + end_array.nbytes - start) // 8
    flat = getattr(d, first).reshape(-1)
    view = np.lib.stride_tricks.as_strided(flat, shape=(n,), strides=(8,), writeable=True)

    def at(name: str, i: int) -> int:
        a = getattr(d, name)
        offset, rest = divmod(a.ctypes.data - start, 8)
        if a.dtype != np.float64 or rest or offset < 0 or offset + a.size > n or i >= a.size:
            raise RuntimeError(f"mjData.{name} is not in the span {first}..{last}")
        return offset + i

    return view, at


class MuJoCoEngine:
    """The rig's engine protocol (:class:`physics.engine.Engine`) on MuJoCo.

    ``urdf_path`` has the rig's names; ``params`` and ``build`` must match it.
    """

    name: ClassVar[str] = "mujoco"

    def __init__(
        self,
        urdf_path: Path,
        params: VehicleParams,
        build: VehicleBuild,
        rig: RigSettings,
        settings: MuJoCoSettings,
    ) -> None:
        settings.check_rig(rig)  # a solref MuJoCo would change at this step is refused
        self.urdf_path = Path(urdf_path)
        self.params, self.build, self.rig, self.settings = params, build, rig, settings
        self.time_step = rig.time_step
        self.spec: mujoco.MjSpec | None = None
        self.model: mujoco.MjModel | None = None
        self.data: mujoco.MjData | None = None
        self._target = (0.0, 0.0)
        self._dsteer = rig.steer_rate * rig.time_step  # largest steering-target step, rad
        self._radii = [build.wheel_radius(w) for w in WHEELS]

    # -- the world ----------------------------------------------------------------------
    def build_world(self) -> None:
        """Compile the model (:func:`physics.mujoco_world.build_spec`); fresh data."""
        spec = mujoco_world.build_spec(
            self.urdf_path, self.params, self.build, self.rig, self.settings
        )
        m = spec.compile()
        self.spec, self.model = spec, m
        self.data = d = mujoco.MjData(m)
        lay = self.layout = mujoco_world.layout(m)
        mujoco_world.check_servo(m, lay)  # a servo the step cannot integrate is refused
        self._root_q, self._root_v, self._vadr = lay.root_q, lay.root_v, lay.vadr
        self._tractor, self._trailer, self._floor = lay.tractor, lay.trailer, lay.floor
        self._wheel_of, self._brake_dofs = lay.wheel_of, lay.brake_dofs
        # Views into mjData used at every step (valid for the life of ``self.data``).
        self._site_xpos = d.site_xpos
        self._xmat_tractor = d.xmat[self._tractor]
        self._xmat_trailer = d.xmat[self._trailer]
        self._qpos = d.qpos
        self._ctrl = d.ctrl
        self._i_sl, self._i_sr = lay.qadr["steer_left"], lay.qadr["steer_right"]
        self._i_hitch = lay.qadr["hitch"]
        self._tyre = self.rig.tyre is not None
        self._tyre_views(d, lay)
        check_read_back(self)

    def _tyre_views(self, d: mujoco.MjData, lay: mujoco_world.Layout) -> None:
        """The tyre contact's buffers, and the views and flat indices its sample and apply
        read at every step (valid for the life of ``d``): so that what is needed of mjData's
        main buffer is read with one struct read, as plain floats, and written with one
        ``pack_into`` per carrier."""
        n_w = len(WHEELS)
        self._loads = [0.0] * n_w  # normal load per wheel of the last solve, N
        self._points = [[0.0, 0.0, 0.0] for _ in WHEELS]  # contact point per wheel
        self._applied = [0.0] * (2 * n_w)  # the tyre forces last applied, N
        # The contact list tyre_sample last mapped (its geom pairs' bytes), each contact's
        # wheel (or -1), the index of each wheel's last contact in it (or -1), whether every
        # wheel has one, and the flat indices of their points in ``contact.pos``.
        self._geoms = b""
        self._contact_wheel: list[int] = []
        self._last_contact = [-1] * n_w
        self._every_wheel = False
        self._pick_points = operator.itemgetter(*range(n_w))  # each wheel's last contact
        self._ids: tuple[int, ...] | None = None  # the list's geom pairs and rows, as read
        # (wheel, efc row) of each wheel's contact, and the rows' itemgetter (_load_rows).
        self._rows: tuple[list, Any] = ([], None)
        self._rows_ncon = 0  # the length of the list _load_rows was read on
        # Views of the contact list's fields per number of contacts (_contact_fields).
        self._contact_views: dict[int, tuple] = {}
        self._contact_start: int | None = None
        # _load_rows of each wheel-floor contact of the current contact list as tyre_sample
        # read it; None once the list may have changed (_cache_loads then reads the list).
        self._load_rows: tuple[list, Any] | None = None
        # The carriers, each body once (ascending ids), and on each its wheels in WHEELS
        # order, each with its slices in the sample and the forces: (n, 5 n, 5 n + 5, 2 n,
        # 2 n + 1).
        carriers = sorted(set(lay.carriers))
        self._carrier_wheels = [
            tuple((n, 5 * n, 5 * n + 5, 2 * n, 2 * n + 1)
                  for n, c in enumerate(lay.carriers) if c == b)
            for b in carriers
        ]  # fmt: skip
        # One flat view over mjData's arrays from xfrc_applied to cvel (_buffer_view), and
        # one struct read (_reader) of what tyre_sample needs of it: the vehicle tree's
        # subtree centre of mass, and per carrier _CARRIER_READ.
        self._buffer, at = _buffer_view(d, "xfrc_applied", "cvel")
        reads = {"subtree_com": [at("subtree_com", 3 * lay.root_body + k) for k in range(3)]}
        for name, (n, ks) in _CARRIER_READ.items():
            reads[name] = [at(name, n * b + k) for b in carriers for k in ks]
        self._read, slices = _reader(self._buffer, reads)
        self._read_slices = tuple(slices[name] for name in ("subtree_com", *_CARRIER_READ))
        self._com: tuple[float, ...] = ()  # the carriers' centres of mass of the last sample
        # xfrc_applied as bytes, and each carrier's (force, torque) row's byte offset in it.
        self._xfrc = memoryview(d.xfrc_applied).cast("B")
        self._xfrc_offsets = [_XFRC_ROW.size * b for b in carriers]

    def settings_in_use(self) -> dict[str, Any]:
        """The settings the compiled model holds (:func:`physics.mujoco_world.settings_in_use`)."""
        return mujoco_world.settings_in_use(self._model(), self.layout)

    def _model(self) -> mujoco.MjModel:
        if self.model is None:
            raise RuntimeError("MuJoCoEngine is closed")
        return self.model

    def _d(self) -> mujoco.MjData:
        if self.data is None:
            raise RuntimeError("MuJoCoEngine is closed")
        return self.data

    def total_mass(self) -> float:
        """Mass of the compiled model, kg."""
        return float(np.sum(self._model().body_mass))

    def close(self) -> None:
        """Drop the model and data."""
        self.spec = self.model = self.data = None

    # -- the start primitives (physics.start.place calls them in this order) -------------
    def preset(self, start: StartState) -> None:
        m, d = self._model(), self._d()
        mujoco.mj_resetData(m, d)
        r0 = self._root_q
        th = start.theta0
        d.qpos[r0 : r0 + 3] = (0.0, 0.0, self.build.rear_wheel_radius)
        d.qpos[r0 + 3 : r0 + 7] = (math.cos(th / 2), 0.0, 0.0, math.sin(th / 2))
        self._set_joint_angles(start)
        self._target = (start.steer_left, start.steer_right)
        d.ctrl[:] = (start.steer_left, start.steer_right, 0.0, 0.0)

    def hold_still(self, duration: float) -> None:
        """Step ``duration`` s with every wheel spin and the hitch braked, then free them.

        With the tyre contact (frictionless wheels, which would slide on braked spins) the
        bodies are held instead: after every step the tractor's horizontal velocity and
        yaw rate and the hitch's yaw rate are set to zero, leaving height, roll and pitch
        free to settle. No tyre force acts while held.
        """
        m, d = self._model(), self._d()
        n = round(duration / self.time_step)
        if self._tyre:
            rv, hitch = self._root_v, self._vadr["hitch"]
            qvel = d.qvel
            for _ in range(n):
                mujoco.mj_step(m, d)
                qvel[rv] = qvel[rv + 1] = qvel[rv + 5] = qvel[hitch] = 0.0
            return
        self.brake(True)
        try:
            for _ in range(n):
                mujoco.mj_step(m, d)
        finally:
            self.brake(False)

    def brake(self, on: bool, torque: float = BRAKE_TORQUE) -> None:
        """Brake (or free) every wheel spin and the hitch's yaw joint (never ``hitch_pitch``,
        as in PyBullet): each joint's ``frictionloss`` (N m), a dry-friction constraint the
        solver treats with the contacts. Off is exactly 0 (then no constraint row)."""
        self._model().dof_frictionloss[self._brake_dofs] = torque if on else 0.0

    def recentre(self, start: StartState) -> None:
        d = self._d()
        r0 = self._root_q
        q = d.qpos[r0 + 3 : r0 + 7].copy()
        rot = np.empty(9)
        mujoco.mju_quat2Mat(rot, q)
        dyaw = wrap_angle(start.theta0 - math.atan2(rot[3], rot[0]))
        qz = np.array([math.cos(dyaw / 2), 0.0, 0.0, math.sin(dyaw / 2)])
        q_new = np.empty(4)
        mujoco.mju_mulQuat(q_new, qz, q)
        mujoco.mju_normalize4(q_new)
        d.qpos[r0 : r0 + 2] = (0.0, 0.0)
        d.qpos[r0 + 3 : r0 + 7] = q_new
        self._set_joint_angles(start)

    def _set_joint_angles(self, start: StartState) -> None:
        q = self._d().qpos
        q[self._i_hitch] = start.beta0
        q[self._i_sl] = start.steer_left
        q[self._i_sr] = start.steer_right

    def set_velocities(self, start: StartState) -> None:
        """The start velocities; then ``mj_forward``: the kinematics, contacts and forces
        of the start state (what :meth:`read` and :meth:`sample` read)."""
        m, d = self._model(), self._d()
        r0, rv = self._root_q, self._root_v
        rot = np.empty(9)
        mujoco.mju_quat2Mat(rot, d.qpos[r0 + 3 : r0 + 7].copy())
        theta_s = math.atan2(rot[3], rot[0])
        v, wz = start.speed, start.yaw_rate
        d.qvel[:] = 0.0
        d.qvel[rv : rv + 3] = (v * math.cos(theta_s), v * math.sin(theta_s), 0.0)  # B's velocity
        # free joint angular velocity is in the body frame: R^T (0, 0, wz)
        d.qvel[rv + 3 : rv + 6] = (rot[6] * wz, rot[7] * wz, rot[8] * wz)
        spins = start.wheel_spins
        for w in WHEELS:
            d.qvel[self._vadr[f"{w}_spin"]] = spins[w]
        d.qvel[self._vadr["hitch"]] = start.hitch_rate
        d.ctrl[:] = (start.steer_left, start.steer_right, spins["rear_left"], spins["rear_right"])
        mujoco.mj_forward(m, d)  # positions, contacts and velocities of the start state
        if self._tyre:
            self._load_rows = None  # a new contact list
            self._cache_loads()

    # -- the loop ------------------------------------------------------------------------
    def read(self) -> Pose:
        """The pose after the last step (from ``mj_step1`` of the split step)."""
        (xa, ya, _), (xb, yb, _), (xc, yc, _), (xd, yd, _) = self._site_xpos.tolist()
        r = self._xmat_tractor.tolist()
        q = self._qpos.tolist()
        return _new_pose(Pose, (
            xa, ya, xb, yb, xc, yc, xd, yd, math.atan2(r[3], r[0]),
            q[self._i_hitch], q[self._i_sl], q[self._i_sr], r[8], self._xmat_trailer.item(8),
        ))  # fmt: skip

    def command(
        self, steer_left: float, steer_right: float, spin_left: float, spin_right: float
    ) -> None:
        """Actuator targets: steering angles (rad, rate-limited here), rear spin rates (rad/s).

        Each steering target moves towards its command by at most ``rig.steer_rate * time_step``
        per call (one call per step): MuJoCo's position actuator has no rate limit.
        """
        dmax = self._dsteer
        tl, tr = self._target
        if steer_left > tl + dmax:
            steer_left = tl + dmax
        elif steer_left < tl - dmax:
            steer_left = tl - dmax
        if steer_right > tr + dmax:
            steer_right = tr + dmax
        elif steer_right < tr - dmax:
            steer_right = tr - dmax
        self._target = (steer_left, steer_right)
        self._ctrl[:] = (steer_left, steer_right, spin_left, spin_right)

    def step(self) -> None:
        """One physics step; afterwards the kinematics and contacts are those of the new state."""
        m, d = self.model, self.data
        mujoco.mj_step2(m, d)
        if self._tyre:  # the contact forces of the solve just made, before the new list
            self._cache_loads()
            self._load_rows = None  # mj_step1 makes a new contact list
        mujoco.mj_step1(m, d)

    # -- the tyre contact (physics.tyre_contact): sample and apply ------------------------
    def _cache_loads(self) -> None:
        """Each wheel's normal load from the last constraint solve (``efc_force`` of its
        condim-1 contact, laid out for the contact list it was solved on), N.

        :meth:`step` calls it between ``mj_step2`` and ``mj_step1``, so the tyre of the next
        step sees the load of the state one step old: an explicit normal load, like the
        forces. A second solve per step (as :meth:`_contacts` does for the diagnostics)
        would double the step's cost. The contacts' wheels and rows are those
        :meth:`tyre_sample` read on the same list (the list the solve used), or read here
        if no sample was taken on it. (A caller that moves the bodies and remakes the list
        with ``mj_forward`` after :meth:`tyre_sample` must sample again before stepping.)
        """
        d = self.data
        load_rows = self._load_rows
        ncon = d.ncon
        if load_rows is not None and self._rows_ncon != ncon:  # not the list sampled
            load_rows = None
        if load_rows is None:  # read the list
            if ncon:
                geom, efc_address, *_ = self._contact_fields(ncon)
                self._map_contacts(geom)
                load_rows = _load_rows(self._contact_wheel, efc_address.tolist())
            else:
                load_rows = ([], None)
        rows, pick = load_rows
        if pick is not None:  # one row per wheel
            self._loads = pick(d.efc_force.tolist())
            return
        loads = [0.0] * len(WHEELS)
        if rows:
            efc = d.efc_force.tolist()
            for w, a in rows:
                loads[w] += efc[a]
        self._loads = loads

    def _contact_fields(self, ncon: int) -> tuple:
        """Views of the contact list's ``geom``, ``efc_address`` and ``pos`` when it has
        ``ncon`` contacts, and a read of every contact's geom pair and efc address, ``(g1,
        g2, a, ...)``, as plain ints (one :class:`struct.Struct`); made once per ``ncon``.

        MuJoCo puts the list at the start of mjData's arena at every collision
        (``mj_clearEfc``: ``d->contact = (mjContact*) d->arena``, src/engine/engine_io.h), so
        a view of ``ncon`` contacts stays the view of every later list of that length;
        each new view is checked to start where the first did.
        """
        fields = self._contact_views.get(ncon)
        if fields is None:
            con = self.data.contact
            start = con.pos.ctypes.data
            if self._contact_start is None:
                self._contact_start = start
            elif start != self._contact_start:
                raise RuntimeError("mjData.contact moved: the kept views would be stale")
            # Byte offsets from the first contact's point: the list is an array of
            # mjContact (stride bytes each), read up to the last contact's efc address.
            stride = con.pos.strides[0]
            at_geom = con.geom.ctypes.data - start
            at_adr = con.efc_address.ctypes.data - start
            if con.geom.dtype != np.int32 or con.efc_address.dtype != np.int32:
                raise RuntimeError("mjContact's geom and efc_address are not int32")
            end = (ncon - 1) * stride + at_adr + 4
            span = np.lib.stride_tricks.as_strided(
                con.pos, shape=(-(-end // 8),), strides=(8,), writeable=False
            )
            ids = _gather(
                [(i * stride + at, code) for i in range(ncon)
                 for at, code in ((at_geom, "ii"), (at_adr, "i"))]
            )  # fmt: skip
            fields = (
                con.geom,
                con.efc_address,
                con.pos,
                functools.partial(ids.unpack_from, span),
            )
            self._contact_views[ncon] = fields
        return fields

    def _map_contacts(self, geom: np.ndarray) -> None:
        """Map the contact list of geom pairs ``geom`` (``mjData.contact.geom``): each
        contact's wheel (-1: not a wheel on the floor), each wheel's last contact (-1: none;
        an itemgetter of them if every wheel has one), kept with the pairs (as bytes)."""
        floor, wheel_of = self._floor, self._wheel_of
        self._geoms = geom.tobytes()
        self._ids = None  # the rows (wheel, efc row) are read again on this map
        self._contact_wheel = [
            wheel_of[g2] if g1 == floor else wheel_of[g1] if g2 == floor else -1
            for g1, g2 in geom.tolist()
        ]
        last = [-1] * len(WHEELS)
        for i, w in enumerate(self._contact_wheel):
            if w >= 0:
                last[w] = i
        self._last_contact = last
        self._every_wheel = min(last) >= 0
        if self._every_wheel:
            self._pick_points = operator.itemgetter(*last)

    def tyre_sample(self) -> list[float]:
        """Per wheel ``(v_x, v_y, c, s, F_z)`` of the current state (module docstring of
        :mod:`physics.tyre_contact`): the carrier's velocity at the contact point, its
        heading, the load of the last solve.

        The carrier's velocity at a point p is ``v + w x (p - c)`` from its ``cvel`` (angular,
        then linear at the subtree centre of mass c of the vehicle's tree, fixed-frame
        axes). A wheel without contact takes the point below its centre. Plain floats:
        the contact list's geom pairs and rows checked with one struct read
        (:meth:`_contact_fields`), the points read with ``tolist``, the carriers with one
        struct read of the main buffer (:func:`_reader`). The list's wheels are mapped
        again only when its geom pairs change (they rarely do), and its rows read again
        only when its geom pairs or efc addresses change.
        """
        d = self.data
        ncon = d.ncon
        if ncon:
            geom, adrs, pos, read_ids = self._contact_fields(ncon)
            ids = read_ids()
            if ids != self._ids:  # the geom pairs or the efc addresses changed
                if geom.tobytes() != self._geoms:
                    self._map_contacts(geom)
                self._ids = ids
                self._rows = _load_rows(self._contact_wheel, adrs.tolist())
            self._load_rows, self._rows_ncon = self._rows, ncon
            if self._every_wheel:  # the points, WHEELS order (tolist: cheaper than a
                # struct read here, which would have to group the floats in threes)
                points = self._pick_points(pos.tolist())
            else:
                points = self._points_below(pos.tolist())
        else:
            self._load_rows, self._rows_ncon = ([], None), 0
            points = self._points_below([])
        self._points = points
        values = self._read()
        at_com, at_axis, at_xipos, at_cvel = self._read_slices
        cx, cy, cz = values[at_com]
        self._com = values[at_xipos]
        axes, cvel = iter(values[at_axis]), iter(values[at_cvel])
        loads = self._loads
        out = [0.0] * (5 * len(WHEELS))
        for wheels, hx, hy, wx, wy, wz, vx, vy in zip(
            self._carrier_wheels, axes, axes, cvel, cvel, cvel, cvel, cvel, strict=True
        ):
            norm = sqrt(hx * hx + hy * hy)
            c, s = hx / norm, hy / norm  # the heading, once per carrier
            for n, i, j, _, _ in wheels:
                px, py, pz = points[n]
                rx, ry, rz = px - cx, py - cy, pz - cz
                out[i:j] = (vx + wy * rz - wz * ry, vy + wz * rx - wx * rz, c, s, loads[n])
        return out

    def _points_below(self, pos: list[list[float]]) -> list[list[float]]:
        """Each wheel's contact point, WHEELS order, from the contacts' points ``pos``: its
        last contact's, or the point below its centre if it has none."""
        d, out = self.data, []
        if len(pos) != len(self._contact_wheel):  # a list not mapped (none at all)
            last = [-1] * len(WHEELS)
        else:
            last = self._last_contact
        for n, i in enumerate(last):
            if i >= 0:
                out.append(pos[i])
            else:
                x, y, z = d.xpos[self.layout.wheel_bodies[n]].tolist()
                out.append([x, y, z - self._radii[n]])
        return out

    def tyre_apply(self, forces: list[float]) -> None:
        """Apply per wheel ``(F_x, F_y)`` (N, fixed frame) at its contact point to its
        carrier, for the next step: ``xfrc_applied`` (force, and its moment ``(p - x_i) x F``
        about the body's centre of mass ``xipos``), every carrier's row rewritten each
        step (``mj_step`` does not clear it), packed into mjData's bytes. The centres of
        mass are those of the last :meth:`tyre_sample`, as are the points."""
        self._applied = forces
        com = iter(self._com)
        points, xfrc, pack = self._points, self._xfrc, _XFRC_ROW.pack_into
        for cx, cy, cz, wheels, offset in zip(
            com, com, com, self._carrier_wheels, self._xfrc_offsets, strict=True
        ):
            fx_b = fy_b = tx = ty = tz = 0.0  # the sums over its wheels, in WHEELS order
            for n, _, _, i, j in wheels:
                fx, fy = forces[i], forces[j]
                px, py, pz = points[n]
                rx, ry, rz = px - cx, py - cy, pz - cz
                fx_b += fx
                fy_b += fy
                tx -= rz * fy  # (r x F) with F = (fx, fy, 0)
                ty += rz * fx
                tz += rx * fy - ry * fx
            pack(xfrc, offset, fx_b, fy_b, 0.0, tx, ty, tz)

    # -- diagnostics ------------------------------------------------------------------------
    def _contacts(self) -> tuple[list, list, list]:
        """Per wheel: contact point, normal load (N) and friction force on the wheel (world).

        After the split step, ``mj_step1`` has made the new contact list while
        ``efc_force`` still holds the last solve, laid out for the old list (or
        uninitialised arena memory): reading it then gives another contact's force, or
        garbage. So the forces of the current state are solved first with
        ``mj_forwardSkip`` from the velocity stage on. That solve starts from the same
        warm start as the next ``mj_step2``, which therefore computes the same forces:
        sampling does not change the trajectory (bit-identical, tested).

        Plain Python over the few contacts: cheaper than numpy on arrays this small.
        """
        m, d = self._model(), self._d()
        mujoco.mj_forwardSkip(m, d, mujoco.mjtStage.mjSTAGE_VEL, 1)
        n_w = len(WHEELS)
        nan = math.nan
        point = [[nan, nan, nan] for _ in range(n_w)]
        load = [0.0] * n_w
        friction = [[0.0, 0.0, 0.0] for _ in range(n_w)]
        ncon = d.ncon
        if ncon:
            con = d.contact
            g1s, g2s = con.geom1.tolist(), con.geom2.tolist()
            frames, positions = con.frame.tolist(), con.pos.tolist()
            floor, wheel_of = self._floor, self._wheel_of
            elliptic = self.settings.cone == "elliptic"
            tyre = self._tyre
            if elliptic or tyre:  # mj_contactForce would copy efc_force then
                efc, adrs = d.efc_force.tolist(), con.efc_address.tolist()
            f6 = np.zeros(6)
            for i in range(ncon):
                g1, g2 = g1s[i], g2s[i]
                if g1 == floor:
                    w, sign = wheel_of[g2], 1.0  # the force of geom1 on geom2
                elif g2 == floor:
                    w, sign = wheel_of[g1], -1.0
                else:
                    continue
                if w < 0:
                    continue
                if tyre:  # condim 1: one row, the normal force; the tyre's force instead
                    fn, f1, f2 = efc[adrs[i]], 0.0, 0.0
                elif elliptic:
                    a = adrs[i]
                    fn, f1, f2 = efc[a], efc[a + 1], efc[a + 2]
                else:
                    mujoco.mj_contactForce(m, d, i, f6)  # the pyramid's edges to n / t1 / t2
                    fn, f1, f2 = f6[0], f6[1], f6[2]
                fr = frames[i]  # rows: normal, tangent 1, tangent 2
                fr_w = friction[w]
                for k in range(3):  # tangential part on the wheel: t1 f1 + t2 f2
                    fr_w[k] += sign * (fr[3 + k] * f1 + fr[6 + k] * f2)
                point[w] = positions[i]
                load[w] += fn
        if self._tyre:  # the horizontal force on the wheel is the tyre's, last applied
            f = self._applied
            for n in range(n_w):
                friction[n] = [f[2 * n], f[2 * n + 1], 0.0]
        return point, load, friction

    def wheel_loads(self) -> dict[str, float]:
        """Normal force of the floor on each wheel in the current state, N."""
        _, load, _ = self._contacts()
        return {w: float(x) for w, x in zip(WHEELS, load, strict=True)}

    def sample(self) -> tuple[float, ...]:
        """Velocities, positions and per-wheel contact forces of the current state, in
        :data:`physics.rig.SAMPLE_FIELDS` order."""
        m, d = self._model(), self._d()
        v6 = np.zeros(6)
        mujoco.mj_objectVelocity(m, d, mujoco.mjtObj.mjOBJ_BODY, self._tractor, v6, 0)
        ang, lin = v6[:3].tolist(), v6[3:].tolist()  # at the tractor COM, world frame
        mujoco.mj_objectVelocity(m, d, mujoco.mjtObj.mjOBJ_XBODY, self._trailer, v6, 0)
        ang_t, lin_c = v6[:3].tolist(), v6[3:].tolist()  # at C (trailer frame origin)
        point, load, friction = self._contacts()
        out = [
            *d.xipos[self._tractor].tolist(), *lin, *ang,
            *d.xpos[self._trailer].tolist(), *lin_c, *ang_t,
            *d.xpos[self._tractor].tolist(),
        ]  # fmt: skip
        for n in range(len(WHEELS)):
            out.extend((*point[n], load[n], *friction[n]))
        return tuple(out)

    def report(self) -> dict[str, Any]:
        """What MuJoCo says of the run: its warning counters (printed to stderr, not raised)."""
        return {"warnings": mujoco_world.warnings(self._d())}

    def penetration(self) -> float:
        """Deepest wheel-floor penetration in the current state, m (>= 0)."""
        return mujoco_world.penetration(self._d())
