-- mrvalve FEMM driver: builds, solves and post-processes one axisymmetric valve.
--
-- Dialect: Lua 4.0 as embedded in FEMM 4.2 and in xfemm's femmcli. The script
-- must also run, with the Lua 4.0 library names supplied, in a Lua 5.1 test
-- harness, so it keeps to the subset the two share: numeric for loops with
-- getn(), functions defined at top level that read only their arguments, their
-- own locals and globals, no true/false, no string methods, no library tables.
--
-- Data: the MRV_* globals of the prelude that mrvalve renders above this text
-- (lengths in mm, as FEMM is told; volumes in mm^3; currents in A).
--   MRV_NODES     {{r, z}, ...}                     unique nodes of the planar arrangement
--   MRV_SEGMENTS  {{i, j, on_boundary}, ...}        1-based node indices; on_boundary = 1 or 0
--   MRV_BOUNDARY  {kind, name, bdry_format, c0, radius, zc, maxseg, lo, hi}
--                 kind "open": a semicircle of radius `radius` about (0, zc), from node lo
--                 to node hi (the ends of the axis line), with the
--                 mixed condition (1/mu0) dA/dn + c0 A = 0 (c0 = 2/(mu0 R), the dipole
--                 far field); kind "box": A = 0 on the segments flagged on_boundary
--   MRV_MATERIALS {{name, mu, sigma, lamtype, strands, wire_d, bh = {{B, H}, ...}}, ...}
--   MRV_CIRCUITS  {{tag, name, current}, ...}       one series circuit per coil
--   MRV_LABELS    {{r, z, material, automesh, meshsize, circuit, turns, group}, ...}
--   MRV_PROBES    {{tag, name, points = {{r, z, length}, ...}}, ...}
--   MRV_PARTS     {{tag, name, points = {{r, z, volume}, ...}}, ...}
--   MRV_STEPS     {{tag, coil, current}, ...}       re-solves for the incremental inductance
--   MRV_FEM, MRV_RESULTS  paths as FEMM sees them; MRV_QUIT = 1 to close FEMM at the end
--
-- Results file: one record per line, a keyword then fields separated by spaces,
-- numbers as %.14e, "nan" where FEMM returned nothing; the last line is
-- "END mrvalve", so a file cut short by an error is recognised.

function mrv_real(x)
  -- FEMM's numbers are complex; re() gives the real part (absent in plain Lua)
  if x == nil then
    return nil
  end
  if re then
    return re(x)
  end
  return x
end

function mrv_put(fh, x)
  local v = mrv_real(x)
  if v == nil then
    write(fh, " nan")
  else
    write(fh, format(" %.14e", v))
  end
end

function mrv_materials()
  for k = 1, getn(MRV_MATERIALS) do
    local m = MRV_MATERIALS[k]
    mi_addmaterial(m.name, m.mu, m.mu, 0, 0, m.sigma, 0, 0, 1, m.lamtype, 0, 0, m.strands, m.wire_d)
    for j = 1, getn(m.bh) do
      mi_addbhpoint(m.name, m.bh[j][1], m.bh[j][2])
    end
  end
end

function mrv_circuits()
  for k = 1, getn(MRV_CIRCUITS) do
    mi_addcircprop(MRV_CIRCUITS[k].name, MRV_CIRCUITS[k].current, 1)
  end
end

function mrv_geometry()
  for k = 1, getn(MRV_NODES) do
    mi_addnode(MRV_NODES[k][1], MRV_NODES[k][2])
  end
  for k = 1, getn(MRV_SEGMENTS) do
    local a = MRV_NODES[MRV_SEGMENTS[k][1]]
    local b = MRV_NODES[MRV_SEGMENTS[k][2]]
    mi_addsegment(a[1], a[2], b[1], b[2])
  end
end

function mrv_boundary()
  local bd = MRV_BOUNDARY
  mi_addboundprop(bd.name, 0, 0, 0, 0, 0, 0, bd.c0, 0, bd.bdry_format)
  if bd.kind == "open" then
    -- from the axis line's lower end counter-clockwise (through r > 0) to its upper end
    local lo = MRV_NODES[bd.lo]
    local hi = MRV_NODES[bd.hi]
    mi_addarc(lo[1], lo[2], hi[1], hi[2], 180, bd.maxseg)
    mi_clearselected()
    mi_selectarcsegment(bd.radius, bd.zc)
    mi_setarcsegmentprop(bd.maxseg, bd.name, 0, 0)
    mi_clearselected()
  end
  for k = 1, getn(MRV_SEGMENTS) do
    if MRV_SEGMENTS[k][3] == 1 then
      local a = MRV_NODES[MRV_SEGMENTS[k][1]]
      local b = MRV_NODES[MRV_SEGMENTS[k][2]]
      mi_clearselected()
      mi_selectsegment(0.5 * (a[1] + b[1]), 0.5 * (a[2] + b[2]))
      mi_setsegmentprop(bd.name, 0, 1, 0, 0)
    end
  end
  mi_clearselected()
end

function mrv_labels()
  for k = 1, getn(MRV_LABELS) do
    local b = MRV_LABELS[k]
    mi_addblocklabel(b.r, b.z)
    mi_clearselected()
    mi_selectlabel(b.r, b.z)
    mi_setblockprop(b.material, b.automesh, b.meshsize, b.circuit, 0, b.group, b.turns)
    mi_clearselected()
  end
end

function mrv_solve()
  mi_analyze(1)
  mi_loadsolution()
end

function mrv_write_circuits(fh)
  for k = 1, getn(MRV_CIRCUITS) do
    local cur, volt, flux = mo_getcircuitproperties(MRV_CIRCUITS[k].name)
    write(fh, "CIRCUIT ", MRV_CIRCUITS[k].tag)
    mrv_put(fh, cur)
    mrv_put(fh, volt)
    mrv_put(fh, flux)
    write(fh, "\n")
  end
end

function mrv_write_energy(fh)
  -- every block once: mo_selectblock toggles, and each label sits in its own block
  mo_seteditmode("area")
  mo_clearblock()
  for k = 1, getn(MRV_LABELS) do
    mo_selectblock(MRV_LABELS[k].r, MRV_LABELS[k].z)
  end
  local energy = mo_blockintegral(2)
  local coenergy = mo_blockintegral(17)
  mo_clearblock()
  write(fh, "ENERGY")
  mrv_put(fh, energy)
  mrv_put(fh, coenergy)
  write(fh, "\n")
end

function mrv_write_mesh(fh)
  -- mesh size, where this FEMM build can tell it
  if mo_numnodes then
    write(fh, "MESH")
    mrv_put(fh, mo_numnodes())
    if mo_numelements then
      mrv_put(fh, mo_numelements())
    end
    write(fh, "\n")
  end
end

function mrv_write_samples(fh, keyword, sets)
  -- {r, z, weight} points; B_r, B_z, H_r, H_z from mo_getpointvalues (values 2, 3, 6, 7)
  for s = 1, getn(sets) do
    local pts = sets[s].points
    for k = 1, getn(pts) do
      local a, b1, b2, sig, e, h1, h2 = mo_getpointvalues(pts[k][1], pts[k][2])
      write(fh, keyword, " ", sets[s].tag)
      mrv_put(fh, pts[k][1])
      mrv_put(fh, pts[k][2])
      mrv_put(fh, pts[k][3])
      mrv_put(fh, b1)
      mrv_put(fh, b2)
      mrv_put(fh, h1)
      mrv_put(fh, h2)
      write(fh, "\n")
    end
  end
end

function mrv_write_names(fh)
  for k = 1, getn(MRV_CIRCUITS) do
    write(fh, "NAME ", MRV_CIRCUITS[k].tag, " ", MRV_CIRCUITS[k].name, "\n")
  end
  for k = 1, getn(MRV_PROBES) do
    write(fh, "NAME ", MRV_PROBES[k].tag, " ", MRV_PROBES[k].name, "\n")
  end
  for k = 1, getn(MRV_PARTS) do
    write(fh, "NAME ", MRV_PARTS[k].tag, " ", MRV_PARTS[k].name, "\n")
  end
end

function mrv_perturbed(fh)
  -- each coil's current stepped up and down in turn, the others held
  for k = 1, getn(MRV_STEPS) do
    local c = MRV_CIRCUITS[MRV_STEPS[k].coil]
    mi_modifycircprop(c.name, 1, MRV_STEPS[k].current)
    mrv_solve()
    write(fh, "SOLVE ", MRV_STEPS[k].tag, "\n")
    mrv_write_circuits(fh)
    mi_modifycircprop(c.name, 1, c.current)
  end
end

-- build ------------------------------------------------------------------------
newdocument(0)
mi_probdef(0, "millimeters", "axi", 1e-8, 0, 30, 0)
if mi_smartmesh then
  mi_smartmesh(0)
end
mrv_materials()
mrv_circuits()
mrv_geometry()
mrv_boundary()
mrv_labels()
mi_saveas(MRV_FEM)

MRV_FH = openfile(MRV_RESULTS, "w")
if MRV_FH == nil then
  error("mrvalve: cannot write the results file " .. MRV_RESULTS)
end
write(MRV_FH, "mrvalve-femm-results 1 units mm T A/m A V Wb J\n")
mrv_write_names(MRV_FH)

-- solve at the requested currents and report everything -------------------------
mrv_solve()
write(MRV_FH, "SOLVE base\n")
mrv_write_circuits(MRV_FH)
mrv_write_energy(MRV_FH)
mrv_write_mesh(MRV_FH)
mrv_write_samples(MRV_FH, "PROBE", MRV_PROBES)
mrv_write_samples(MRV_FH, "PART", MRV_PARTS)

-- incremental inductance: central differences of the flux linkages ------------
mrv_perturbed(MRV_FH)

write(MRV_FH, "END mrvalve\n")
closefile(MRV_FH)
mo_close()
mi_close()
if MRV_QUIT == 1 then
  quit()
end
