"""Property cards: PROD, PBAR, PSHEAR, PELAS, PSHELL and the NASTRAN-95 plate and membrane properties.

All plate and membrane properties become the model's one ``ShellProperty`` (PSHELL semantics), so
they share one id space there; NASTRAN-95 kept one per card type. The same id on two property cards
is accepted when both mean the same property, and is an error otherwise.

Field layouts are NASA's User's Manual (``um/BULK.TXT``); "one or two … may be defined on a single
card" (PSHEAR, PQUAD2, PTRIA2, PQDMEM, PQDMEM1, PQDMEM2, PTRMEM, PELAS) means fields 2-5 and 6-9.
"""

from __future__ import annotations

from solver.fe.bdf.cards.bulk import BulkData, entity
from solver.fe.bdf.fields import Card
from solver.fe.model import BarProperty, RodProperty, ShearProperty, ShellProperty, SpringProperty

# PSHELL defaults (UM PSHELL): 12I/T³ = 1.0 (a homogeneous plate), TS/T = 0.833333 (5/6).
BENDING_RATIO = 1.0
TS_T = 0.833333


def prod(card: Card, bulk: BulkData) -> None:
    """``PID MID A J C NSM``; C only recovers torsional stress."""
    pid = card.identify(card.integer(1, "PID"))
    A, J, nsm = card.real(3, "A"), card.real(4, "J", 0.0), card.real(6, "NSM", 0.0)
    prop = entity(RodProperty, card, pid, id=pid, mid=card.integer(2, "MID"), A=A, J=J, nsm=nsm)
    bulk.define(bulk.rod_properties, pid, prop, card, "rod property")


def pbar(card: Card, bulk: BulkData) -> None:
    """``PID MID A I1 I2 J NSM / C1 C2 D1 D2 E1 E2 F1 F2 / K1 K2 I12``; C-F are stress points."""
    pid = card.identify(card.integer(1, "PID"))
    values = {name: card.real(p, name, 0.0) for p, name in ((4, "I1"), (5, "I2"), (6, "J"), (7, "NSM"), (19, "I12"))}
    # UM PBAR: blank K1/K2 (and, by MSC's rule, 0.0) mean no shear flexibility.
    k1, k2 = (card.real(p, name, None) or None for p, name in ((17, "K1"), (18, "K2")))
    nsm = values.pop("NSM")
    prop = entity(
        BarProperty, card, pid, id=pid, mid=card.integer(2, "MID"), A=card.real(3, "A"), nsm=nsm, k1=k1, k2=k2, **values
    )
    bulk.define(bulk.bar_properties, pid, prop, card, "bar property")


def pshear(card: Card, bulk: BulkData) -> None:
    """NASTRAN-95 ``PID MID T NSM`` twice; MSC ``PID MID T NSM F1 F2`` (reals in fields 6-7)."""
    if isinstance(card.value(5), float) or isinstance(card.value(6), float):
        # MSC's F1/F2 add extensional effectiveness to the panel edges; NASTRAN-95's CSHEAR (and ours)
        # carries shear only, so only the default 0.0 can be read faithfully.
        if card.real(5, "F1", 0.0) or card.real(6, "F2", 0.0):
            raise card.error("PSHEAR F1/F2 (extensional effectiveness of the edges) are not supported", 5)
        groups = (1,)
    else:
        groups = (1, 5)
    for first in _present(card, groups):
        pid = card.identify(card.integer(first, "PID"))
        t, nsm = card.real(first + 2, "T"), card.real(first + 3, "NSM", 0.0)
        prop = entity(ShearProperty, card, pid, id=pid, mid=card.integer(first + 1, "MID"), t=t, nsm=nsm)
        bulk.define(bulk.shear_properties, pid, prop, card, "shear property")


def pelas(card: Card, bulk: BulkData) -> None:
    """``PID K GE S`` twice; GE (structural damping) and S (stress coefficient) do not enter K or M."""
    for first in _present(card, (1, 5)):
        pid = card.identify(card.integer(first, "PID"))
        prop = entity(SpringProperty, card, pid, id=pid, k=card.real(first + 1, "K"))
        bulk.define(bulk.spring_properties, pid, prop, card, "spring property")


def pshell(card: Card, bulk: BulkData) -> None:
    """``PID MID1 T MID2 12I/T³ MID3 TS/T NSM / Z1 Z2 MID4 MCSID SCSID ZO`` (COSMIC and MSC)."""
    pid = card.identify(card.integer(1, "PID"))
    if not card.blank(11):
        raise card.error("MID4 (membrane-bending coupling) is not supported", 11)
    if card.real(14, "ZO", 0.0):
        raise card.error("ZO (offset of the reference plane) is not supported", 14)
    mid2 = card.integer(4, "MID2", None)
    if mid2 is not None and mid2 < 0:
        raise card.error(f"MID2 = {mid2} (plane strain) is not supported", 4)
    _shell(
        card,
        bulk,
        pid,
        mid1=card.integer(2, "MID1", None),
        t=card.real(3, "T"),
        mid2=mid2,
        bending_ratio=card.real(5, "12I/T3", BENDING_RATIO),
        mid3=card.integer(6, "MID3", None),
        ts_t=card.real(7, "TS/T", TS_T),
        nsm=card.real(8, "NSM", 0.0),
    )


def pquad1(card: Card, bulk: BulkData) -> None:
    """PQUAD1/PTRIA1 ``PID MID1 T1 MID2 I MID3 T3 NSM``, mapped onto PSHELL.

    I is the bending inertia per unit width, so 12I/T³ = 12·I/T1³ and TS/T = T3/T1; T3 = 0 or a
    blank MID3 is rigid in transverse shear (UM PQUAD1 remark 2); structural mass uses T1 only.
    Without T1 (a bending-only plate) the thickness is the one whose T³/12 is I.
    """
    pid = card.identify(card.integer(1, "PID"))
    mid1, t1 = card.integer(2, "MID1", None) or None, card.real(3, "T1", None) or None
    mid2, inertia = card.integer(4, "MID2", None) or None, card.real(5, "I", None) or None
    mid3, t3 = card.integer(6, "MID3", None) or None, card.real(7, "T3", None) or None
    if t1 is None:
        if inertia is None:
            raise card.error("neither a membrane thickness T1 nor a bending inertia I is given", 3)
        mid1, t = None, (12.0 * inertia) ** (1.0 / 3.0)
    else:
        t = t1
    bending = mid2 is not None and inertia is not None
    shear = bending and mid3 is not None and t3 is not None
    _shell(
        card,
        bulk,
        pid,
        mid1=mid1,
        t=t,
        mid2=mid2 if bending else None,
        bending_ratio=12.0 * inertia / t**3 if bending else BENDING_RATIO,
        mid3=mid3 if shear else None,
        ts_t=t3 / t if shear else TS_T,
        nsm=card.real(8, "NSM", 0.0),
    )


def pquad2(card: Card, bulk: BulkData) -> None:
    """PQUAD2/PTRIA2 ``PID MID T NSM`` twice: a homogeneous plate, bending I = T³/12 and shear on T.

    So PSHELL ``MID T MID 1.0 MID 1.0 NSM``: TS/T is 1.0, not 5/6 (UM PQUAD2 remark 2).
    """
    for first in _present(card, (1, 5)):
        pid = card.identify(card.integer(first, "PID"))
        mid = card.integer(first + 1, "MID")
        t, nsm = card.real(first + 2, "T"), card.real(first + 3, "NSM", 0.0)
        _shell(card, bulk, pid, mid1=mid, t=t, mid2=mid, bending_ratio=1.0, mid3=mid, ts_t=1.0, nsm=nsm)


def pmembrane(card: Card, bulk: BulkData) -> None:
    """PQDMEM/PQDMEM1/PQDMEM2/PTRMEM ``PID MID T NSM`` twice: membrane only, no bending."""
    for first in _present(card, (1, 5)):
        pid = card.identify(card.integer(first, "PID"))
        t, nsm = card.real(first + 2, "T"), card.real(first + 3, "NSM", 0.0)
        _shell(card, bulk, pid, mid1=card.integer(first + 1, "MID"), t=t, mid2=None, nsm=nsm)


def _shell(card: Card, bulk: BulkData, pid: int, **values) -> None:
    prop = entity(ShellProperty, card, pid, id=pid, **values)
    earlier = bulk.shell_properties.get(pid)
    if earlier is not None and earlier.card.name != card.name and _same(earlier.value, prop):
        return  # the same plate property under two NASTRAN-95 card types (e.g. PQDMEM and PTRMEM)
    bulk.define(bulk.shell_properties, pid, prop, card, "shell property")


def _same(a: ShellProperty, b: ShellProperty) -> bool:
    return a.model_dump(exclude={"source"}) == b.model_dump(exclude={"source"})


def _present(card: Card, starts: tuple[int, ...]) -> list[int]:
    """The groups of a two-entities card that are filled in (the second one is optional)."""
    return [s for s in starts if s == starts[0] or not card.blank(s)]
