"""A recording stand-in for FEMM, to run mrvalve's Lua without FEMM (tests only).

`run_script` executes a script in a real Lua interpreter (lupa's Lua 5.1) in a
sandbox (a chunk environment) that holds only the Lua 4.0 library names FEMM's Lua offers (getn,
format, openfile, write, ...), not Lua 5's tables (string, io, table, ...), so a
script that leans on Lua 5 fails here as it would in FEMM. The mi_ functions
appear with ``newdocument(0)`` and the mo_ ones with ``mi_loadsolution()``, as
in FEMM; they record the model (nodes, segments, arc, labels, materials,
circuits, boundaries) with FEMM's selection rules (select toggles, drawing
clears the selection) and answer post-processing queries from a field model
at the currents of the last analysis.

Lengths are in mm, as the script gives them to FEMM.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import shapely

try:  # Lua 5.1 is the closest to FEMM's 4.0; any lupa build's Lua will do
    from lupa import lua51 as lua
except ImportError:  # pragma: no cover
    import lupa as lua
from shapely.geometry import LineString, Point

MU0 = 4e-7 * math.pi


class FakeFemmError(Exception):
    """What FEMM would show in a modal dialog."""


class AnalyticField:
    """B = s·(a·r·z, b + c·r²) with s = Σ I (A), H = B/μ0 (mm in, T and A/m out).

    Circuits, in the order FEMM defined them: λ = M·I + k·I³ (Wb), V = R·I;
    the energy and co-energy are both ½ Σ λ·I.
    """

    def __init__(self, m: np.ndarray | None = None, k: float = 0.0):
        self.m = m
        self.k = k

    def solve(self, currents: dict[str, float]) -> AnalyticField:
        self.coils = list(currents)
        n = len(self.coils)
        self.amps = np.array([currents[c] for c in self.coils], dtype=float)
        self.matrix = 0.1 * np.eye(n) + 0.01 if self.m is None else np.asarray(self.m)
        self.resistance = np.linspace(2.0, 5.0, n)
        return self

    def b(self, r: float, z: float) -> tuple[float, float]:
        s = float(np.sum(self.amps))
        return s * 1e-3 * r * z, s * (0.2 + 1e-4 * r * r)

    def point(self, r: float, z: float) -> tuple[float, float, float, float]:
        br, bz = self.b(r, z)
        return br, bz, br / MU0, bz / MU0

    def flux(self) -> np.ndarray:
        return self.matrix @ self.amps + self.k * self.amps**3

    def circuit(self, name: str) -> tuple[float, float, float]:
        k = self.coils.index(name)
        return float(self.amps[k]), float(self.resistance[k] * self.amps[k]), float(self.flux()[k])

    def energy(self) -> tuple[float, float]:
        w = 0.5 * float(self.flux() @ self.amps)
        return w, w


@dataclass
class Label:
    r: float
    z: float
    props: tuple | None = None


@dataclass
class Edge:
    a: int
    b: int
    bc: str | None = None


@dataclass
class Arc:
    a: int
    b: int
    angle: float
    maxseg: float
    bc: str | None = None


@dataclass
class FakeFemm:
    """The recorded model and the fake solver state."""

    field_model: object
    nodes: list[tuple[float, float]] = field(default_factory=list)
    edges: list[Edge] = field(default_factory=list)
    arcs: list[Arc] = field(default_factory=list)
    labels: list[Label] = field(default_factory=list)
    materials: dict[str, dict] = field(default_factory=dict)
    circuits: dict[str, dict] = field(default_factory=dict)
    boundprops: dict[str, tuple] = field(default_factory=dict)
    calls: list[tuple] = field(default_factory=list)
    probdef: tuple | None = None
    saved: str | None = None
    analyses: list[dict[str, float]] = field(default_factory=list)
    quit_called: bool = False
    selected: dict[str, set] = field(default_factory=lambda: {"label": set(), "edge": set(), "arc": set()})
    blocks_selected: set = field(default_factory=set)
    env: object = None
    _faces: list | None = None

    # -- geometry queries ------------------------------------------------------------
    def node_index(self, r: float, z: float) -> int:
        for k, (x, y) in enumerate(self.nodes):
            if abs(x - r) < 1e-7 and abs(y - z) < 1e-7:
                return k
        raise FakeFemmError(f"no node at ({r}, {z}): FEMM would join the nearest one instead")

    def arc_points(self, arc: Arc, n: int = 720) -> np.ndarray:
        """Polyline of an arc, counter-clockwise from node a to node b."""
        p, q = np.array(self.nodes[arc.a]), np.array(self.nodes[arc.b])
        half = math.radians(arc.angle) / 2
        chord = q - p
        mid = (p + q) / 2
        normal = np.array([-chord[1], chord[0]]) / np.hypot(*chord)
        centre = mid + normal * (np.hypot(*chord) / 2) / math.tan(half)
        a0 = math.atan2(*(p - centre)[::-1])
        radius = np.hypot(*(p - centre))
        t = a0 + np.linspace(0.0, math.radians(arc.angle), n + 1)
        pts = np.column_stack([centre[0] + radius * np.cos(t), centre[1] + radius * np.sin(t)])
        pts[0], pts[-1] = p, q
        return pts

    def linework(self) -> list[LineString]:
        lines = [LineString([self.nodes[e.a], self.nodes[e.b]]) for e in self.edges]
        lines += [LineString(self.arc_points(a)) for a in self.arcs]
        return lines

    def faces(self) -> list:
        """The regions the recorded outlines enclose (polygonize)."""
        if self._faces is None:
            self._faces = list(shapely.get_parts(shapely.polygonize(self.linework())))
            for f in self._faces:
                shapely.prepare(f)
        return self._faces

    def face_of(self, r: float, z: float) -> int | None:
        for k, f in enumerate(self.faces()):
            if shapely.contains_xy(f, r, z):
                return k
        return None

    # -- registration ----------------------------------------------------------------
    def install(self, env, names: list[str]) -> None:
        for name in names:
            env[name] = getattr(self, name)

    def mi_names(self) -> list[str]:
        return [n for n in dir(self) if n.startswith("mi_")]

    def mo_names(self) -> list[str]:
        return [n for n in dir(self) if n.startswith("mo_")]

    def _log(self, name, *args):
        self.calls.append((name, *args))

    # -- document ----------------------------------------------------------------------
    def newdocument(self, kind):
        self._log("newdocument", kind)
        if kind != 0:
            raise FakeFemmError("only magnetics documents are faked")
        self.install(self.env, self.mi_names())

    def quit(self):
        self.quit_called = True

    # -- mi_ ---------------------------------------------------------------------------
    def mi_probdef(self, *args):
        self._log("mi_probdef", *args)
        self.probdef = args

    def mi_smartmesh(self, flag):
        self._log("mi_smartmesh", flag)

    def mi_addmaterial(self, *args):
        self._log("mi_addmaterial", *args)
        if len(args) != 14:
            raise FakeFemmError(f"mi_addmaterial given {len(args)} arguments, expected all 14")
        if args[0] in self.materials:
            raise FakeFemmError(f"material {args[0]!r} added twice")
        keys = ("name", "mu_x", "mu_y", "h_c", "j", "cduct", "lam_d", "phi_hmax", "lam_fill", "lamtype",
                "phi_hx", "phi_hy", "nstrands", "wired")
        self.materials[args[0]] = dict(zip(keys, args, strict=True)) | {"bh": []}

    def mi_addbhpoint(self, name, b, h):
        self._log("mi_addbhpoint", name, b, h)
        if name not in self.materials:
            raise FakeFemmError(f"B-H point for unknown material {name!r}")
        self.materials[name]["bh"].append((b, h))

    def mi_addcircprop(self, name, current, kind):
        self._log("mi_addcircprop", name, current, kind)
        if name in self.circuits:
            raise FakeFemmError(f"circuit {name!r} added twice")
        self.circuits[name] = {"current": current, "type": kind}

    def mi_modifycircprop(self, name, k, value):
        self._log("mi_modifycircprop", name, k, value)
        if name not in self.circuits or k != 1:
            raise FakeFemmError(f"mi_modifycircprop({name!r}, {k}) is not a current change")
        self.circuits[name]["current"] = value

    def mi_addnode(self, r, z):
        self._log("mi_addnode", r, z)
        if r < -1e-6:
            raise FakeFemmError("domain must lie in r>=0")
        for x, y in self.nodes:
            if math.hypot(x - r, y - z) < 1e-7:
                raise FakeFemmError(f"node ({r}, {z}) added twice")
        self.nodes.append((r, z))

    def mi_addsegment(self, r1, z1, r2, z2):
        self._log("mi_addsegment", r1, z1, r2, z2)
        a, b = self.node_index(r1, z1), self.node_index(r2, z2)
        if a == b or any({e.a, e.b} == {a, b} for e in self.edges):
            raise FakeFemmError(f"segment {a}-{b} is degenerate or added twice")
        self.edges.append(Edge(a, b))
        self._clear()

    def mi_addarc(self, r1, z1, r2, z2, angle, maxseg):
        self._log("mi_addarc", r1, z1, r2, z2, angle, maxseg)
        self.arcs.append(Arc(self.node_index(r1, z1), self.node_index(r2, z2), angle, maxseg))
        self._clear()

    def mi_addblocklabel(self, r, z):
        self._log("mi_addblocklabel", r, z)
        self.labels.append(Label(r, z))

    def mi_addboundprop(self, name, *args):
        self._log("mi_addboundprop", name, *args)
        self.boundprops[name] = args

    def _clear(self):
        for s in self.selected.values():
            s.clear()

    def mi_clearselected(self):
        self._clear()

    def _toggle(self, kind, k):
        sel = self.selected[kind]
        sel.symmetric_difference_update({k})

    def mi_selectlabel(self, r, z):
        d = [math.hypot(lb.r - r, lb.z - z) for lb in self.labels]
        self._toggle("label", int(np.argmin(d)))

    def mi_selectsegment(self, r, z):
        d = [LineString([self.nodes[e.a], self.nodes[e.b]]).distance(Point(r, z)) for e in self.edges]
        self._toggle("edge", int(np.argmin(d)))

    def mi_selectarcsegment(self, r, z):
        d = [LineString(self.arc_points(a)).distance(Point(r, z)) for a in self.arcs]
        self._toggle("arc", int(np.argmin(d)))

    def mi_setblockprop(self, material, automesh, meshsize, circuit, magdir, group, turns):
        self._log("mi_setblockprop", material, automesh, meshsize, circuit, magdir, group, turns)
        if not self.selected["label"]:
            raise FakeFemmError("mi_setblockprop with no label selected")
        for k in self.selected["label"]:
            self.labels[k].props = (material, automesh, meshsize, circuit, magdir, group, turns)

    def mi_setsegmentprop(self, bc, elemsize, automesh, hide, group):
        for k in self.selected["edge"]:
            self.edges[k].bc = bc

    def mi_setarcsegmentprop(self, maxsegdeg, bc, hide, group):
        if maxsegdeg > 10:
            raise FakeFemmError("arc maxsegdeg above 10")
        for k in self.selected["arc"]:
            self.arcs[k].bc = bc

    def mi_saveas(self, path):
        self._log("mi_saveas", path)
        self.saved = path

    def mi_analyze(self, flag=None):
        self._log("mi_analyze", flag)
        if self.saved is None:
            raise FakeFemmError("A data file must be loaded, or the current data must saved.")
        for lb in self.labels:
            if lb.props is None:
                raise FakeFemmError(f"block label at ({lb.r}, {lb.z}) has no properties")
            material, _, _, circuit, *_ = lb.props
            if material not in self.materials:
                raise FakeFemmError(f"material {material!r} is not defined")
            if circuit != "<None>" and circuit not in self.circuits:
                raise FakeFemmError(f"circuit {circuit!r} is not defined")
        for item in [*self.edges, *self.arcs]:
            if item.bc is not None and item.bc not in self.boundprops:
                raise FakeFemmError(f"boundary {item.bc!r} is not defined")
        self.analyses.append({name: c["current"] for name, c in self.circuits.items()})

    def mi_loadsolution(self):
        self._log("mi_loadsolution")
        if not self.analyses:
            raise FakeFemmError("no solution to load")
        self.field_model.solve(self.analyses[-1])
        self.install(self.env, self.mo_names())

    def mi_close(self):
        self._log("mi_close")

    # -- mo_ ---------------------------------------------------------------------------
    def mo_getpointvalues(self, r, z):
        if self.face_of(r, z) is None:
            return ()
        br, bz, hr, hz = self.field_model.point(r, z)
        return (0.0, br, bz, 0.0, 0.0, hr, hz, 0.0, 0.0, 1.0, 1.0, 0.0, 0.0, 0.0)

    def mo_getcircuitproperties(self, name):
        if name not in self.circuits:
            return ()
        return self.field_model.circuit(name)

    def mo_seteditmode(self, mode):
        self._log("mo_seteditmode", mode)
        if mode not in ("point", "contour", "area"):
            raise FakeFemmError(f"unknown edit mode {mode!r}")

    def mo_clearblock(self):
        self.blocks_selected.clear()

    def mo_selectblock(self, r, z):
        k = self.face_of(r, z)
        if k is not None:
            self.blocks_selected.symmetric_difference_update({k})

    def mo_blockintegral(self, kind):
        if not self.blocks_selected:
            raise FakeFemmError("mo_blockintegral with no block selected")
        share = len(self.blocks_selected) / len(self.faces())
        energy, coenergy = self.field_model.energy()
        if kind == 2:
            return energy * share
        if kind == 17:
            return coenergy * share
        raise FakeFemmError(f"block integral {kind} is not faked")

    def mo_numnodes(self):
        return 4321

    def mo_numelements(self):
        return 8000

    def mo_close(self):
        self._log("mo_close")


_SANDBOX = """
function(fake)
  local env = {}
  env.format = string.format
  env.strlen = string.len
  env.strsub = string.sub
  env.strfind = string.find
  env.gsub = string.gsub
  env.getn = function(t) return #t end
  env.tostring = tostring
  env.tonumber = tonumber
  env.type = type
  env.error = error
  env.print = print
  env.sqrt = math.sqrt
  env.abs = math.abs
  env.floor = math.floor
  env.sin = math.sin
  env.cos = math.cos
  env.openfile = function(name, mode) return io.open(name, mode) end
  env.closefile = function(h) h:close() end
  env.write = function(h, ...)
    if io.type(h) ~= "file" then error("write: the first argument must be a file handle") end
    for i = 1, select("#", ...) do
      local v = select(i, ...)
      if type(v) ~= "string" then
        error("write: only strings are written (format numbers first; FEMM prints complex ones)")
      end
      h:write(v)
    end
  end
  env.newdocument = function(k) return fake.newdocument(k) end
  env.quit = function() return fake.quit() end
  return env
end
"""

_RUN = """
function(source, env)
  local chunk, message
  if setfenv then
    chunk, message = loadstring(source, "=valve.lua")
    if chunk then setfenv(chunk, env) end
  else
    chunk, message = load(source, "=valve.lua", "t", env)
  end
  if chunk == nil then error(message) end
  chunk()
  return env
end
"""


def run_script(script: str, field_model) -> FakeFemm:
    """Run `script` against a fresh fake FEMM; Lua errors raise lupa's LuaError."""
    runtime = lua.LuaRuntime(unpack_returned_tuples=True)
    fake = FakeFemm(field_model)
    fake.env = runtime.eval(_SANDBOX)(fake)
    runtime.eval(_RUN)(script, fake.env)
    return fake
