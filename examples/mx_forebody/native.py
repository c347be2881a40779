"""The native ``StructuralModel`` of the sled, made from the card data as the NASTRAN reader would.

Built from the same ``DeckData`` as the deck, with the reader's mapping rules (UM remarks), so
that reading the deck back gives this model exactly; ``build_model`` adds the 1 g load set.
"""

from __future__ import annotations

from solver.fe import model as fe
from solver.fe.assembly import assemble

from .design import EIGR_F2, GRAVITY, LOAD_SET, METHOD_SET, N_MODES, SPC_SET, UNITS, SledDesign, fieldable
from .layout import DeckData, deck_data


def model_from_data(data: DeckData) -> fe.StructuralModel:
    """The ``StructuralModel`` the NASTRAN reader makes of these cards (its mapping rules, UM remarks)."""
    materials = [fe.Material(id=m, E=E, G=G, nu=nu, rho=rho or 0.0) for m, E, G, nu, rho in data.materials]
    shell_props = []
    for pid, mid1, t1, mid2, inertia, mid3, t3, nsm in data.pquad1:
        # PQUAD1 → PSHELL: 12I/T³ = 12·I/T1³, TS/T = T3/T1 (UM PQUAD1; the reader's rule).
        shell_props.append(
            fe.ShellProperty(
                id=pid,
                mid1=mid1,
                t=t1,
                mid2=mid2,
                bending_ratio=12.0 * inertia / t1**3,
                mid3=mid3,
                ts_t=t3 / t1,
                nsm=nsm or 0.0,
            )
        )
    for pid, mid, t, nsm in data.pquad2 + data.ptria2:
        # PQUAD2/PTRIA2: homogeneous plate, bending T³/12 and transverse shear on T (TS/T = 1.0).
        shell_props.append(
            fe.ShellProperty(id=pid, mid1=mid, t=t, mid2=mid, bending_ratio=1.0, mid3=mid, ts_t=1.0, nsm=nsm or 0.0)
        )
    by_card = {c: [e for e in data.elements if e.card == c] for c in ("CQUAD1", "CQUAD2", "CTRIA2", "CSHEAR", "CROD")}
    # CQUAD1/CQUAD2 keep NASTRAN-95's own QDMEM + QDPLT ("quad1"); CTRIA2 is the MITC3 triangle.
    shells = [fe.Shell(id=e.id, pid=e.pid, kind="quad1", grids=e.grids) for e in by_card["CQUAD1"] + by_card["CQUAD2"]]
    shells += [fe.Shell(id=e.id, pid=e.pid, kind="tria3", grids=e.grids) for e in by_card["CTRIA2"]]
    return fe.StructuralModel(
        title=data.title,
        units=UNITS,
        grids=[fe.Grid(id=g, xyz=xyz, ps=ps) for g, (xyz, ps) in data.grids.items()],
        materials=materials,
        rod_properties=[fe.RodProperty(id=p, mid=m, A=a) for p, m, a in data.prod],
        shear_properties=[fe.ShearProperty(id=p, mid=m, t=t, nsm=nsm or 0.0) for p, m, t, nsm in data.pshear],
        shell_properties=shell_props,
        rods=[fe.Rod(id=e.id, pid=e.pid, grids=e.grids) for e in by_card["CROD"]],
        shear_panels=[fe.ShearPanel(id=e.id, pid=e.pid, grids=e.grids) for e in by_card["CSHEAR"]],
        shells=sorted(shells, key=lambda s: s.id),
        spc_sets={SPC_SET: [fe.SpcEntry(grid=g, components="123") for g in data.slippers.values()]},
        load_sets={
            LOAD_SET: [fe.PointLoad(grid=g, magnitude=f, direction=(n1, n2, n3)) for g, f, n1, n2, n3 in data.forces]
        }
        if data.forces
        else {},
        eigen_methods={
            METHOD_SET: fe.EigenMethod(f_min_hz=0.0, f_max_hz=EIGR_F2, n_modes=N_MODES, normalization="max")
        },
        case=fe.CaseControl(spc=SPC_SET, method=METHOD_SET, load=LOAD_SET if data.forces else None),
    )


def build_model(d: SledDesign | None = None) -> fe.StructuralModel:
    """The sled model, with its 1 g load set (the weight of every lumped mass, downward)."""
    d = d or SledDesign()
    bare = model_from_data(deck_data(d))
    return model_from_data(deck_data(d, gravity_forces(bare)))


def gravity_forces(model: fe.StructuralModel) -> list[tuple]:
    """FORCE cards for 1 g down: each grid's lumped vertical mass times g (SLEDNAS-style FORCE set)."""
    m_z = assemble(model).mass_diagonal_basic.reshape(-1, 6)[:, 2]
    return [(g.id, fieldable(m * GRAVITY), 0.0, 0.0, -1.0) for g, m in zip(model.grids, m_z, strict=True) if m > 0.0]
