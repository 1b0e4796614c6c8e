#!/usr/bin/env python3
"""make_shoulder_model.py - writes models/shoulder_desapio13.json, the
chapter's torque-actuated shoulder (De Sapio, Khatib & Delp 2012, sec. 2.3-2.4;
MATH.md sec. 5), in three variants:

  constrained  the chapter's reparameterization: 13 coordinates in the
               chapter's order, the 6 holonomic constraints of MATH eq. (37)
               (q1..q5 = c_i q7, q8 = -q6), p = 7 degrees of freedom, no
               "undo" rotations;
  simple       the same chain with the girdle q1..q5 locked at 0, keeping
               q8 = -q6 (MATH 5.3, last paragraph);
  holzbaur     Holzbaur et al. (2005)'s own topology with its undo rotations
               (unrotscap, unrothum) and couplings, hand and fingers locked
               (one rigid hand body): the anatomical reference.

Every variant carries the same 20 shoulder-spanning muscles of Holzbaur
(2005) with their wrap objects (docs/models.md, "Muscles").

Usage:  python3 scripts/make_shoulder_model.py [--out models/shoulder_desapio13.json]
                [--osim PATH/upper_limb.osim]
        python3 scripts/make_shoulder_model.py --measure   (pose and path-point
                differences, docs/models.md)

Python 3 standard library only. The kinematic and inertial numbers are written
here, each with the element of the published model it was read from. The
muscles (parameters, curves, path points, wrap objects) are read at generation
time from Holzbaur's upper_limb.osim (xml.etree), by default
../shared/data/holzbaur2005_upper_limb/upper_limb.osim next to the repository
(--osim to give another path). The JSON is committed: nothing reads
../shared/data at run time.

  [H]  Holzbaur, Murray & Delp (2005), the OpenSim model "Stanford VA Upper
       Limb Model", file upper_limb.osim (OpenSim test suite copy,
       Apache-2.0): joint centres, joint axes, coupling functions, ranges.
  [M]  MoBL 2016 "ideal muscles" model (Saul et al. 2014; opensim-core
       TaskSpace example), file mobl_2016_ideal_muscles.osim: masses, mass
       centres and inertias (the Holzbaur file has none).

Conventions (docs/model-format.md): SI units, radians; a custom joint lists six
axes (three rotations applied in order, body-fixed, then three translations in
the parent frame), each with the coordinates it depends on and a function.
"""
import argparse
import json
import math
import os
import sys

PI = math.pi

# ------------------------------------------------------------ the numbers

# [H] joint axes (TransformAxis <axis>, 12 digits as printed in upper_limb.osim)
AX_SC_R2 = [0.015299995323, 0.989298697571, -0.145099955643]    # sternoclavicular rotation1
AX_SC_R3 = [-0.994472543667, 0.0, -0.104996951820]              # sternoclavicular rotation2
AX_SC_3 = [-0.103812017405, 0.145416024380, 0.983909164962]     # sternoclavicular rotation3 (constant 0)
AX_AC_R2 = [0.157094932444, 0.947268592643, -0.279290879896]    # acromioclavicular rotation1
AX_AC_R3 = [-0.754084039566, 0.297594015615, 0.585487030720]    # acromioclavicular rotation2
AX_AC_R1 = [0.637699853329, 0.118599972722, 0.761099824947]     # acromioclavicular rotation3
AX_GH_Y = [0.004800000888, 0.999089184871, 0.042400007846]      # elv_angle, shoulder1_r2, shoulder_rot
AX_GH_X = [-0.998261355119, 0.002300000818, 0.058898020952]     # shoulder_elv
AX_GH_Z = [0.058797977694, -0.042597983840, 0.997360621637]     # shoulder0/1/2 rotation1 (constant 0)
AX_ELBOW = [0.049400012358, 0.036600009156, 0.998108249695]     # elbow rotation3
AX_PROSUP = [-0.017160993842, 0.992665643782, -0.119667957057]  # radioulnar rotation2
AX_DEV = [-0.819064003050, -0.135611000505, -0.557444002076]    # radiocarpal rotation1
AX_FLEX = [0.956426730291, -0.252206928878, 0.147103958517]     # radiocarpal rotation3
AX_PD_R1 = [0.899135701080, -0.349052883957, -0.264039912219]   # proximal_distal rotation1
AX_PD_R3 = [0.997118526188, 0.010699994916, -0.075100964313]    # proximal_distal rotation3

# [H] joint centres: <location_in_parent> (every <location> and orientation is 0)
LOC_SC = [0.006325, 0.00693, 0.025465]        # sternoclavicular in thorax (thorax welded at ground origin)
LOC_AC = [-0.01433, 0.02007, 0.135535]        # unrotscap in clavicle (acromioclavicular at clavphant origin)
LOC_GH = [-0.00955, -0.034, 0.009]            # unrothum in scapula (shoulder0/1/2 at the same point)
LOC_ELBOW = [0.0061, -0.2904, -0.0123]        # elbow in humerus
LOC_RU = [0.0004, -0.011503, 0.019999]        # radioulnar in ulna
LOC_RC = [0.018, -0.242, 0.025]               # radiocarpal in radius
LOC_PD = [0.003992, -0.015054, 0.002327]      # proximal_distal in lunate

# [H] girdle couplings: 2-point NaturalCubicSplines through (0, 0), i.e. lines;
# slope = end point y / x (CoordinateCouplerConstraint, independent shoulder_elv)
SLOPE_SC_R2 = -0.633554518474 / 2.617993877991   # sternoclavicular_r2_con  (-0.2420)
SLOPE_SC_R3 = 0.322013246993 / 3.141592653590    # sternoclavicular_r3_con  (+0.1025)
SLOPE_AC_R1 = 0.466002910282 / 2.617993877991    # acromioclavicular_r1_con (+0.1780)
SLOPE_AC_R2 = -0.128281700022 / 2.617993877991   # acromioclavicular_r2_con (-0.0490)
SLOPE_AC_R3 = 1.036725575685 / 2.617993877991    # acromioclavicular_r3_con (+0.3960)
# shoulder1_r2_con: spline through (-pi/2, pi/2), (pi, -pi): shoulder1_r2 = -elv_angle
# radiocarpal flexion axis: spline (-pi/2, -pi/4), (pi/2, pi/4) = 0.5 flexion
# proximal_distal_r3_con: spline (-1.2217, -0.6109), (1.2217, 0.6109) = 0.5 flexion
# proximal_distal_r1_con: spline of deviation through these knots. The file
# says NaturalCubicSpline, but OpenSim 4 reads that XML type as a SimmSpline
# (docs/model-format.md), and MoBL writes the same knots as a SimmSpline
# (wrist_hand_r1_con): the model uses simm_spline, as OpenSim evaluates it.
# (The natural cubic spline through these three knots differs by up to
# 0.011 rad.) Every other spline of the model has collinear knots, i.e. is a
# line, and is written as one.
PD_R1_X = [-0.174532925199, 0.0, 0.436332312999]
PD_R1_Y = [-0.261799387799, 0.0, 0.436332312999]

# [H] coordinate ranges (rad) and clamping
RANGE_ELV_ANGLE = [-1.570796326795, 2.268928027593]
RANGE_SHOULDER_ELV = [0.0, 3.141592653590]
RANGE_SHOULDER_ROT = [-1.570796326795, 0.349065850399]
RANGE_ELBOW = [0.0, 2.268928027593]
RANGE_PROSUP = [-1.570796326795, 1.570796326795]
RANGE_DEV = [-0.174532925199, 0.436332312999]
RANGE_FLEX = [-1.221730476396, 1.221730476396]

# [M] inertial properties: mass (kg), mass centre (m, body frame), inertia
# about the mass centre (kg m^2: Ixx Iyy Izz Ixy Ixz Iyz)
MASS = {
    "clavicle": (0.156, [-0.011096, 0.0063723, 0.054168],
                 [0.00024259, 0.00025526, 4.442e-05, -1.898e-05, -6.994e-05, 5.371e-05]),
    "scapula": (0.70396, [-0.054694, -0.035032, -0.043734],
                [0.0012429, 0.0011504, 0.0013651, 0.0004494, 0.00040922, 0.0002411]),
    "humerus": (1.99757, [0.018064, -0.140141, -0.012746],
                [0.01227763, 0.00255133, 0.01257888, -0.00034741, -0.0002325, 0.0012293]),
    "ulna": (1.1053, [0.00971783, -0.0959509, 0.024286],
             [0.00541309, 0.00115318, 0.00494361, 0.00031686, -7.615e-05, 0.00109169]),
    "radius": (0.23359, [0.0336341, -0.181559, 0.0156],
               [0.00043855, 8.859e-05, 0.00040258, 3.014e-05, -4.24e-06, 6.418e-05]),
    "hand": (0.5819, [-0.00301314, -0.0424993, -0.00112205],
             [0.00011, 6e-05, 0.00015, 9e-07, -2e-07, 1.2e-05]),
}
# Sign of the products of inertia. Taken as matrix entries (OpenSim reads
# inertia_xy.. as the off-diagonal entries of the inertia matrix), MoBL's
# clavicle and scapula are not physical: their principal moments violate the
# triangle inequality (clavicle 1.35e-5 + 2.31e-4 < 2.98e-4; scapula
# 7.23e-4 + 1.04e-3 < 2.00e-3), which no rigid body can have. With the
# products negated (the products-of-inertia convention, I_xy = +sum m x y,
# whose matrix entry is -I_xy) all six bodies are physical, and the humerus,
# ulna, radius and hand change by at most 1.6% in their principal moments. The
# project therefore reads MoBL's three products as products of inertia and
# writes their negatives as the matrix entries (docs/models.md).
PRODUCTS_SIGN = -1.0
MASS = {k: (m, com, I[:3] + [PRODUCTS_SIGN * x for x in I[3:]]) for k, (m, com, I) in MASS.items()}

# [M] phantom bodies (clavphant, scapphant, humphant, humphant1, proximal_row)
# have 1e-4 kg. MoBL gives clavphant..humphant1 inertias of 1 kg m^2, which
# would outweigh the humerus's 0.012 kg m^2 eighty times, and proximal_row
# 1e-5 kg m^2. The project uses proximal_row's 1e-5 kg m^2 for every phantom:
# small against the bones (0.1% of the humerus), yet large enough that the
# mass matrix stays well conditioned where two glenohumeral axes line up
# (elv_angle and shoulder1_r2 share an axis at shoulder_elv = 0, and only the
# phantom humphant tells them apart). With 1e-8 kg m^2, tlbf check's KKT
# residual rises to 5e-10 (constrained) and 4e-9 (holzbaur), above its 1e-10
# tolerance; with 1e-5 it is 1e-12 and 7e-12.
PHANTOM = (1e-4, [0.0, 0.0, 0.0], [1e-5, 1e-5, 1e-5, 0.0, 0.0, 0.0])

GRAVITY = [0.0, -9.80665, 0.0]   # [H], [M]

# ------------------------------------------------------------ builders

def lin(slope, intercept=0.0):
    return {"type": "linear", "coefficients": [slope, intercept]}


def const(v=0.0):
    return {"type": "constant", "value": v}


def simm_spline(x, y):
    return {"type": "simm_spline", "x": list(x), "y": list(y)}


def axis(direction, coords=None, fn=None):
    if not coords:
        return {"axis": direction, "coordinates": [], "function": const(0.0)}
    return {"axis": direction, "coordinates": coords, "function": fn or lin(1.0)}


TX, TY, TZ = ([1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0])


def custom(name, parent, child, loc, rotations, child_loc=None):
    """rotations: three axis() entries in application order."""
    assert len(rotations) == 3
    coords = []
    for r in rotations:
        for c in r["coordinates"]:
            if c not in coords:
                coords.append(c)
    return {
        "name": name, "type": "custom", "parent": parent, "child": child,
        "location_in_parent": list(loc), "orientation_in_parent": [0.0, 0.0, 0.0],
        "location_in_child": list(child_loc or [0.0, 0.0, 0.0]),
        "orientation_in_child": [0.0, 0.0, 0.0],
        "coordinates": coords,
        "axes": rotations + [axis(TX), axis(TY), axis(TZ)],
    }


def coord(name, joint, rng, clamped=False, locked=False, default=0.0):
    return {"name": name, "joint": joint, "motion": "rotational", "range": list(rng),
            "default_value": default, "default_speed": 0.0, "locked": locked,
            "clamped": clamped}


def coupling(name, dependent, independent, fn):
    return {"name": name, "dependent": dependent, "independent": [independent], "function": fn}


def body(name, props):
    m, com, inertia = props
    return {"name": name, "mass": m, "mass_center": list(com), "inertia": list(inertia)}


def image(slope, rng):
    a, b = slope * rng[0], slope * rng[1]
    return [min(a, b), max(a, b)]


# The chapter's q1..q5 (NOTES "Mapping to the chapter's 13 q's"), with their
# coupling slope c_i on q7 = shoulder_elv; b_i = 0 (no elv_angle term).
GIRDLE = [("sternoclavicular_r2", SLOPE_SC_R2), ("sternoclavicular_r3", SLOPE_SC_R3),
          ("acromioclavicular_r1", SLOPE_AC_R1), ("acromioclavicular_r2", SLOPE_AC_R2),
          ("acromioclavicular_r3", SLOPE_AC_R3)]


def chapter_variant(simple):
    """constrained (simple=False) or simple (simple=True)."""
    bodies = [body("clavicle", MASS["clavicle"]), body("scapula", MASS["scapula"]),
              body("humphant", PHANTOM), body("humphant1", PHANTOM),
              body("humerus", MASS["humerus"]), body("ulna", MASS["ulna"]),
              body("radius", MASS["radius"]), body("hand", MASS["hand"])]
    joints = [
        # thorax = ground ([H] ground_thorax is a weld at the origin)
        custom("sternoclavicular", "ground", "clavicle", LOC_SC,
               [axis(AX_SC_R2, ["sternoclavicular_r2"]), axis(AX_SC_R3, ["sternoclavicular_r3"]),
                axis(AX_SC_3)]),
        # No unrotscap: the scapula hangs on the clavicle at the AC centre, and
        # keeps Holzbaur's rotation order r2, r3, r1 (coordinates are listed in
        # the chapter's order below, independently of the joint's axis order).
        custom("acromioclavicular", "clavicle", "scapula", LOC_AC,
               [axis(AX_AC_R2, ["acromioclavicular_r2"]), axis(AX_AC_R3, ["acromioclavicular_r3"]),
                axis(AX_AC_R1, ["acromioclavicular_r1"])]),
        # No unrothum: the glenohumeral chain starts on the scapula itself.
        custom("shoulder0", "scapula", "humphant", LOC_GH,
               [axis(AX_GH_Z), axis(AX_GH_Y, ["elv_angle"]), axis(AX_GH_X)]),
        custom("shoulder1", "humphant", "humphant1", [0.0, 0.0, 0.0],
               [axis(AX_GH_Z), axis(AX_GH_X, ["shoulder_elv"]), axis(AX_GH_Y, ["shoulder1_r2"])]),
        custom("shoulder2", "humphant1", "humerus", [0.0, 0.0, 0.0],
               [axis(AX_GH_Z), axis(AX_GH_Y, ["shoulder_rot"]), axis(AX_GH_X)]),
        custom("elbow", "humerus", "ulna", LOC_ELBOW,
               [axis(TX), axis(TY), axis(AX_ELBOW, ["elbow_flexion"])]),
        custom("radioulnar", "ulna", "radius", LOC_RU,
               [axis(TX), axis(AX_PROSUP, ["pro_sup"]), axis(TZ)]),
        # The hand on the wrist flexion chain: one joint at the radiocarpal
        # centre carries deviation and the whole flexion (Holzbaur splits
        # flexion in two halves, radiocarpal + midcarpal, about axes 20 deg
        # apart). The hand frame is Holzbaur's capitate frame: the joint
        # frame sits at -LOC_PD in the hand, so MoBL's hand inertia applies.
        custom("radiocarpal", "radius", "hand", LOC_RC,
               [axis(AX_DEV, ["deviation"]), axis(TY), axis(AX_FLEX, ["flexion"])],
               child_loc=[-v for v in LOC_PD]),
    ]
    # q1..q13 in the chapter's order
    coords = []
    for name, c in GIRDLE:
        j = "sternoclavicular" if name.startswith("sterno") else "acromioclavicular"
        coords.append(coord(name, j, image(c, RANGE_SHOULDER_ELV), locked=simple))
    coords += [
        coord("elv_angle", "shoulder0", RANGE_ELV_ANGLE, clamped=True),
        coord("shoulder_elv", "shoulder1", RANGE_SHOULDER_ELV, clamped=True),
        coord("shoulder1_r2", "shoulder1", image(-1.0, RANGE_ELV_ANGLE)),
        coord("shoulder_rot", "shoulder2", RANGE_SHOULDER_ROT, clamped=True),
        coord("elbow_flexion", "elbow", RANGE_ELBOW, clamped=True),
        coord("pro_sup", "radioulnar", RANGE_PROSUP, clamped=True),
        coord("deviation", "radiocarpal", RANGE_DEV, clamped=True),
        coord("flexion", "radiocarpal", RANGE_FLEX, clamped=True),
    ]
    couplings = []
    if not simple:
        # MATH (37) rows 1-5: q_i - c_i q7 = 0 (b_i = 0)
        for name, c in GIRDLE:
            couplings.append(coupling(name + "_con", name, "shoulder_elv", lin(c)))
    # MATH (37) row 6: q8 + q6 = 0
    couplings.append(coupling("shoulder1_r2_con", "shoulder1_r2", "elv_angle", lin(-1.0)))
    return {"gravity": GRAVITY, "bodies": bodies, "joints": joints, "coordinates": coords,
            "couplings": couplings}


def holzbaur_variant():
    bodies = [body("clavicle", MASS["clavicle"]), body("clavphant", PHANTOM),
              body("scapula", MASS["scapula"]), body("scapphant", PHANTOM),
              body("humphant", PHANTOM), body("humphant1", PHANTOM),
              body("humerus", MASS["humerus"]), body("ulna", MASS["ulna"]),
              body("radius", MASS["radius"]), body("lunate", PHANTOM),
              body("hand", MASS["hand"])]
    joints = [
        custom("sternoclavicular", "ground", "clavicle", LOC_SC,
               [axis(AX_SC_R2, ["sternoclavicular_r2"]), axis(AX_SC_R3, ["sternoclavicular_r3"]),
                axis(AX_SC_3)]),
        custom("unrotscap", "clavicle", "clavphant", LOC_AC,
               [axis(AX_SC_R3, ["unrotscap_r3"]), axis(AX_SC_R2, ["unrotscap_r2"]), axis(AX_SC_3)]),
        custom("acromioclavicular", "clavphant", "scapula", [0.0, 0.0, 0.0],
               [axis(AX_AC_R2, ["acromioclavicular_r2"]), axis(AX_AC_R3, ["acromioclavicular_r3"]),
                axis(AX_AC_R1, ["acromioclavicular_r1"])]),
        custom("unrothum", "scapula", "scapphant", LOC_GH,
               [axis(AX_AC_R1, ["unrothum_r1"]), axis(AX_AC_R3, ["unrothum_r3"]),
                axis(AX_AC_R2, ["unrothum_r2"])]),
        custom("shoulder0", "scapphant", "humphant", [0.0, 0.0, 0.0],
               [axis(AX_GH_Z), axis(AX_GH_Y, ["elv_angle"]), axis(AX_GH_X)]),
        custom("shoulder1", "humphant", "humphant1", [0.0, 0.0, 0.0],
               [axis(AX_GH_Z), axis(AX_GH_X, ["shoulder_elv"]), axis(AX_GH_Y, ["shoulder1_r2"])]),
        custom("shoulder2", "humphant1", "humerus", [0.0, 0.0, 0.0],
               [axis(AX_GH_Z), axis(AX_GH_Y, ["shoulder_rot"]), axis(AX_GH_X)]),
        custom("elbow", "humerus", "ulna", LOC_ELBOW,
               [axis(TX), axis(TY), axis(AX_ELBOW, ["elbow_flexion"])]),
        custom("radioulnar", "ulna", "radius", LOC_RU,
               [axis(TX), axis(AX_PROSUP, ["pro_sup"]), axis(TZ)]),
        # [H] radiocarpal: deviation through an identity spline, flexion halved
        custom("radiocarpal", "radius", "lunate", LOC_RC,
               [axis(AX_DEV, ["deviation"]), axis(TY), axis(AX_FLEX, ["flexion"], lin(0.5))]),
        # [H] proximal_distal (lunate -> capitate); the hand is the capitate
        # with the carpals, metacarpals and fingers welded or locked on it.
        custom("proximal_distal", "lunate", "hand", LOC_PD,
               [axis(AX_PD_R1, ["proximal_distal_r1"]), axis(TY),
                axis(AX_PD_R3, ["proximal_distal_r3"])]),
    ]
    # [H] gives the coupled coordinates the range -99999.9..99999.9; the
    # project writes the image of the independent coordinate's range instead
    # (what the couplings can reach), so range-based sampling stays anatomical.
    E, A, D, F = RANGE_SHOULDER_ELV, RANGE_ELV_ANGLE, RANGE_DEV, RANGE_FLEX
    coords = [
        coord("sternoclavicular_r2", "sternoclavicular", image(SLOPE_SC_R2, E)),
        coord("sternoclavicular_r3", "sternoclavicular", image(SLOPE_SC_R3, E)),
        coord("unrotscap_r3", "unrotscap", image(-SLOPE_SC_R3, E)),
        coord("unrotscap_r2", "unrotscap", image(-SLOPE_SC_R2, E)),
        coord("acromioclavicular_r2", "acromioclavicular", image(SLOPE_AC_R2, E)),
        coord("acromioclavicular_r3", "acromioclavicular", image(SLOPE_AC_R3, E)),
        coord("acromioclavicular_r1", "acromioclavicular", image(SLOPE_AC_R1, E)),
        coord("unrothum_r1", "unrothum", image(-SLOPE_AC_R1, E)),
        coord("unrothum_r3", "unrothum", image(-SLOPE_AC_R3, E)),
        coord("unrothum_r2", "unrothum", image(-SLOPE_AC_R2, E)),
        coord("elv_angle", "shoulder0", RANGE_ELV_ANGLE, clamped=True),
        coord("shoulder_elv", "shoulder1", RANGE_SHOULDER_ELV, clamped=True),
        coord("shoulder1_r2", "shoulder1", image(-1.0, A)),
        coord("shoulder_rot", "shoulder2", RANGE_SHOULDER_ROT, clamped=True),
        coord("elbow_flexion", "elbow", RANGE_ELBOW, clamped=True),
        coord("pro_sup", "radioulnar", RANGE_PROSUP, clamped=True),
        coord("deviation", "radiocarpal", RANGE_DEV, clamped=True),
        coord("flexion", "radiocarpal", RANGE_FLEX, clamped=True),
        coord("proximal_distal_r1", "proximal_distal", [PD_R1_Y[0], PD_R1_Y[-1]]),
        coord("proximal_distal_r3", "proximal_distal", image(0.5, F)),
    ]
    couplings = [
        coupling("sternoclavicular_r2_con", "sternoclavicular_r2", "shoulder_elv", lin(SLOPE_SC_R2)),
        coupling("sternoclavicular_r3_con", "sternoclavicular_r3", "shoulder_elv", lin(SLOPE_SC_R3)),
        coupling("unrotscap_r2_con", "unrotscap_r2", "shoulder_elv", lin(-SLOPE_SC_R2)),
        coupling("unrotscap_r3_con", "unrotscap_r3", "shoulder_elv", lin(-SLOPE_SC_R3)),
        coupling("acromioclavicular_r1_con", "acromioclavicular_r1", "shoulder_elv", lin(SLOPE_AC_R1)),
        coupling("acromioclavicular_r2_con", "acromioclavicular_r2", "shoulder_elv", lin(SLOPE_AC_R2)),
        coupling("acromioclavicular_r3_con", "acromioclavicular_r3", "shoulder_elv", lin(SLOPE_AC_R3)),
        coupling("unrothum_r1_con", "unrothum_r1", "shoulder_elv", lin(-SLOPE_AC_R1)),
        coupling("unrothum_r2_con", "unrothum_r2", "shoulder_elv", lin(-SLOPE_AC_R2)),
        coupling("unrothum_r3_con", "unrothum_r3", "shoulder_elv", lin(-SLOPE_AC_R3)),
        coupling("shoulder1_r2_con", "shoulder1_r2", "elv_angle", lin(-1.0)),
        coupling("proximal_distal_r1_con", "proximal_distal_r1", "deviation", simm_spline(PD_R1_X, PD_R1_Y)),
        coupling("proximal_distal_r3_con", "proximal_distal_r3", "flexion", lin(0.5)),
    ]
    return {"gravity": GRAVITY, "bodies": bodies, "joints": joints, "coordinates": coords,
            "couplings": couplings}


METADATA = {
    "title": "Torque-actuated shoulder of De Sapio, Khatib & Delp (2012), sec. 2.3-2.4",
    "authors": "tlbf project (model assembled from the published models below)",
    "kinematics_source": "Holzbaur, Murray & Delp (2005), Ann Biomed Eng 33:829-840; OpenSim "
                         "model 'Stanford VA Upper Limb Model' (upper_limb.osim, OpenSim test "
                         "suite, Apache-2.0): joint centres, axes, couplings, ranges",
    "inertia_source": "MoBL 2016 ideal-muscles model (Saul et al. 2014, Comput Methods Biomech "
                      "Biomed Engin 18:1445-1458; mobl_2016_ideal_muscles.osim, opensim-core "
                      "TaskSpace example): masses, mass centres, inertias",
    "muscle_source": "Holzbaur, Murray & Delp (2005), upper_limb.osim: the 20 shoulder-spanning "
                     "muscles (Schutte1993Muscle parameters, the <defaults> Hill curves, path "
                     "points, path wraps) and their 26 wrap objects",
    "chapter": "De Sapio V, Khatib O, Delp S (2012). A task-level biomechanical framework for "
               "motion analysis and control synthesis. In: Human Musculoskeletal Biomechanics, "
               "InTech. Sec. 2.3-2.4, eq. (37)",
    "generator": "scripts/make_shoulder_model.py",
    "documentation": "docs/models.md",
}


# ------------------------------------------------------------ muscles
# [H] read from upper_limb.osim at generation time (see the docstring).

# The shoulder-spanning muscles (the file's group "shoulder", 15) and the
# biceps and triceps heads (group "elbow"), in the file's order.
SHOULDER_MUSCLES = ["DELT1", "DELT2", "DELT3", "SUPSP", "INFSP", "SUBSC", "TMIN", "TMAJ",
                    "PECM1", "PECM2", "PECM3", "LAT1", "LAT2", "LAT3", "CORB",
                    "TRIlong", "TRIlat", "TRImed", "BIClong", "BICshort"]
# Holzbaur's thorax is welded to the ground at the origin with no rotation
# (ground_thorax); the model's ground is the thorax.
BODY_RENAME = {"thorax": "ground"}
# Moving-point bodies that stay bodies (kinematic-only, docs/system.md
# "Massless bodies"): DELT2pt2 rides on DELT2pt2a, so each coordinate of the
# point is a function of shoulder_elv plus one of shoulder_rot, which no
# one-coordinate MovingPathPoint component can express; bicpt carries a
# ConditionalPathPoint, and a point cannot be conditional and moving at once.
# Every other moving-point body becomes a MovingPathPoint on its parent.
KINEMATIC_POINT_BODIES = ["DELT2pt2a", "DELT2pt2", "bicpt"]
# Write the <defaults> Hill curves as each muscle's native "curves"
# (docs/model-format.md).
WITH_CURVES = True
CURVE_KEYS = [("active_force_length_curve", "active_force_length"),
              ("passive_force_length_curve", "passive_force_length"),
              ("tendon_force_length_curve", "tendon_force_length")]


def nums(text):
    return [float(v) for v in text.split()]


def osim_function(fe):
    """An OpenSim 1.9 function element as a native function. OpenSim 4 (and
    tlbf's reader) read NaturalCubicSpline / natCubicSpline as a SimmSpline
    (docs/model-format.md): written as simm_spline, as they are evaluated."""
    if fe.tag in ("NaturalCubicSpline", "natCubicSpline", "SimmSpline"):
        return simm_spline(nums(fe.findtext("x")), nums(fe.findtext("y")))
    if fe.tag == "Constant":
        return const(float(fe.findtext("value")))
    raise ValueError(f"upper_limb.osim: function <{fe.tag}> not handled by the generator")


class Osim:
    def __init__(self, path):
        import xml.etree.ElementTree as ET
        self.path = path
        self.root = ET.parse(path).getroot()
        self.bodies = {b.get("name"): b for b in self.root.find(".//BodySet/objects")}
        self.couplers = {}
        for c in self.root.iter("CoordinateCouplerConstraint"):
            self.couplers[c.findtext("dependent_coordinate_name").strip()] = c
        self.muscles = {m.get("name"): m for m in self.root.find(".//ForceSet/objects")}
        self.defaults = self.root.find(".//defaults")

    def joint(self, body):
        return self.bodies[body].find("Joint")[0]

    def parent(self, body):
        return self.joint(body).findtext("parent_body").strip()

    def prop(self, muscle, name):
        """A muscle's property, else its class's <defaults> value (OpenSim 1.9)."""
        v = muscle.find(name)
        if v is None:
            dm = self.defaults.find(muscle.tag)
            v = dm.find(name) if dm is not None else None
        return v

    def is_point_body(self, body):
        """A massless body of the 1.9 moving-point encoding: a CustomJoint
        whose translations are coordinates coupled to joint angles."""
        if body not in self.bodies or self.joint(body).tag != "CustomJoint":
            return False
        tas = self.joint(body).findall(".//TransformAxis")[3:]
        return len(tas) == 3 and all((ta.findtext("coordinates") or "").strip() in self.couplers
                                     for ta in tas)

    def coordinate_default(self, name):
        for c in self.root.iter("Coordinate"):
            if c.get("name") == name:
                return float(c.findtext("default_value"))
        raise KeyError(name)

    def point_body_axes(self, body):
        """The 3 translations of a moving-point body: [(coordinate, coupler
        function of its independent, independent name)], after checking that
        the body sits at its parent's origin, unrotated, with unit axes."""
        j = self.joint(body)
        for tag in ("location_in_parent", "orientation_in_parent", "location", "orientation"):
            assert all(v == 0.0 for v in nums(j.findtext(tag))), (body, tag)
        out = []
        for k, ta in enumerate(j.findall(".//TransformAxis")):
            if k < 3:
                assert ta.find("function")[0].tag == "Constant" and float(
                    ta.find("function")[0].findtext("value")) == 0.0, (body, k)
                continue
            assert nums(ta.findtext("axis")) == [1.0 if i == k - 3 else 0.0 for i in range(3)]
            assert ta.find("function") is None or len(ta.find("function")) == 0, (body, k)
            cn = ta.findtext("coordinates").strip()
            cp = self.couplers[cn]
            assert (cp.findtext("isDisabled") or "false").strip() == "false"
            assert cp.find("scale_factor") is None
            out.append((cn, osim_function(cp.find("coupled_coordinates_function")[0]),
                        cp.findtext("independent_coordinate_names").strip()))
        return out


def shifted(fn, offset):
    """fn + offset: a spline's knots moved up (exact: splines are linear in y)."""
    if offset == 0.0:
        return fn
    if fn["type"] == "simm_spline":
        return simm_spline(fn["x"], [y + offset for y in fn["y"]])
    if fn["type"] == "constant":
        return const(fn["value"] + offset)
    raise ValueError(fn["type"])


def point_name(muscle, pe, k):
    n = pe.get("name") or ""
    return n if n and n != "default" else f"{muscle}-P{k + 1}"  # as tlbf's reader names them


def read_point(osim, muscle, pe, k):
    body = pe.findtext("body").strip()
    loc = nums(pe.findtext("location"))
    p = {"name": point_name(muscle, pe, k)}
    if pe.tag == "ConditionalPathPoint":
        p.update(type="conditional", coordinate=pe.findtext("coordinate").strip(),
                 range=nums(pe.findtext("range")))
    else:
        assert pe.tag == "PathPoint", pe.tag
    if osim.is_point_body(body) and body not in KINEMATIC_POINT_BODIES:
        # a moving-point body on a bone: the point's location in the bone is
        # its location on the point body plus the body's coupled translations
        assert pe.tag == "PathPoint"
        p["type"] = "moving"
        axes = osim.point_body_axes(body)
        p["body"] = BODY_RENAME.get(osim.parent(body), osim.parent(body))
        p["location"] = [feval(f, 0.0) + loc[a] for a, (_, f, _) in enumerate(axes)]
        for a, (_, f, indep) in enumerate(axes):
            p["xyz"[a]] = {"coordinate": indep, "function": shifted(f, loc[a])}
        return p
    p["body"] = BODY_RENAME.get(body, body)
    p["location"] = loc
    return p


def read_wrap_objects(osim, names):
    out = []
    for bname, b in osim.bodies.items():
        ws = b.find("WrapObjectSet")
        if ws is None:
            continue
        for w in ws.find("objects"):
            if w.get("name") not in names:
                continue
            o = {"name": w.get("name"), "body": BODY_RENAME.get(bname, bname)}
            t = w.tag
            if t == "WrapSphere":
                o.update(type="sphere", radius=float(w.findtext("radius")))
            elif t == "WrapCylinder":
                o.update(type="cylinder", radius=float(w.findtext("radius")),
                         length=float(w.findtext("length")))
            elif t == "WrapEllipsoid":
                o.update(type="ellipsoid", radii=nums(w.findtext("dimensions")))
            elif t == "WrapTorus":
                o.update(type="torus", inner_radius=float(w.findtext("inner_radius")),
                         outer_radius=float(w.findtext("outer_radius")))
            else:
                raise ValueError(t)
            o["translation"] = nums(w.findtext("translation") or "0 0 0")
            o["rotation_xyz"] = nums(w.findtext("xyz_body_rotation") or "0 0 0")
            q = (w.findtext("quadrant") or "all").strip().lower()
            o["quadrant"] = q[1:] if q.startswith("+") else q
            o["active"] = (w.findtext("active") or "true").strip() == "true"
            out.append(o)
    return out


def read_curves(osim, m):
    """The Hill curves of the muscle's class from <defaults> (OpenSim 1.9
    natCubicSpline, evaluated as a SimmSpline like every 1.9 spline)."""
    curves = {}
    for tag, key in CURVE_KEYS:
        c = osim.prop(m, tag)
        if c is not None:
            curves[key] = osim_function(c[0])
    return curves


def read_muscle(osim, name):
    m = osim.muscles[name]
    num = lambda tag, dflt: float(osim.prop(m, tag).text) if osim.prop(m, tag) is not None else dflt
    out = {"name": name, "class": m.tag,
           "max_isometric_force": num("max_isometric_force", None),
           "optimal_fiber_length": num("optimal_fiber_length", None),
           "tendon_slack_length": num("tendon_slack_length", None),
           "pennation_angle": num("pennation_angle", 0.0),
           # OpenSim's default is 10; Holzbaur's <defaults> say 0
           "max_contraction_velocity": num("max_contraction_velocity", 10.0)}
    if WITH_CURVES:
        out["curves"] = read_curves(osim, m)
    pts = m.find(".//PathPointSet/objects")
    out["path_points"] = [read_point(osim, name, pe, k) for k, pe in enumerate(pts)]
    wraps = []
    for w in m.findall(".//PathWrapSet/objects/PathWrap"):
        pw = {"wrap_object": w.findtext("wrap_object").strip(),
              "method": (w.findtext("method") or "").strip().lower()}
        rng = nums(w.findtext("range") or "-1 -1")
        pw["range"] = [int(v) for v in rng]
        wraps.append(pw)
    out["path_wraps"] = wraps
    return out


def image_of(fn, rng, pad=1e-3):
    """Range of a coupled point coordinate: the image of its independent
    coordinate's range (sampled; splines may overshoot their knots), 1 mm
    wider (Holzbaur writes -99999.9..99999.9)."""
    vals = [feval(fn, rng[0] + (rng[1] - rng[0]) * i / 2000.0) for i in range(2001)]
    return [min(vals) - pad, max(vals) + pad]


INDEPENDENT_RANGE = {"shoulder_elv": RANGE_SHOULDER_ELV, "shoulder_rot": RANGE_SHOULDER_ROT,
                     "elbow_flexion": RANGE_ELBOW, "pro_sup": RANGE_PROSUP}


def muscle_part(osim):
    """Bodies, joints, coordinates, couplings (of the kinematic-only point
    bodies), wrap objects and muscles shared by the three variants."""
    muscles = [read_muscle(osim, n) for n in SHOULDER_MUSCLES]
    used = []
    for m in muscles:
        for w in m["path_wraps"]:
            if w["wrap_object"] not in used:
                used.append(w["wrap_object"])
    wraps = read_wrap_objects(osim, used)
    assert sorted(w["name"] for w in wraps) == sorted(used)
    bodies, joints, coords, couplings = [], [], [], []
    for b in KINEMATIC_POINT_BODIES:
        parent = BODY_RENAME.get(osim.parent(b), osim.parent(b))
        axes = osim.point_body_axes(b)
        bodies.append({"name": b, "mass": 0.0, "mass_center": [0.0, 0.0, 0.0],
                       "inertia": [0.0] * 6})
        j = custom(b, parent, b, [0.0, 0.0, 0.0], [axis(TX), axis(TY), axis(TZ)])
        j["coordinates"] = [cn for cn, _, _ in axes]
        j["axes"][3:] = [axis(ax, [cn]) for ax, (cn, _, _) in zip((TX, TY, TZ), axes)]
        joints.append(j)
        for cn, fn, indep in axes:
            c = coord(cn, b, image_of(fn, INDEPENDENT_RANGE[indep]),
                      default=osim.coordinate_default(cn))
            c["motion"] = "translational"
            coords.append(c)
            couplings.append(coupling(cn + "_con", cn, indep, fn))
    return {"bodies": bodies, "joints": joints, "coordinates": coords, "couplings": couplings,
            "wrap_objects": wraps, "muscles": muscles}


def with_muscles(model, part):
    """The variant with the shared muscle part appended (point bodies after
    the skeleton, so joints stay listed parent before child)."""
    out = dict(model)
    for k in ("bodies", "joints", "coordinates", "couplings"):
        out[k] = model[k] + part[k]
    out["wrap_objects"] = part["wrap_objects"]
    out["muscles"] = part["muscles"]
    return out


# ------------------------------------------------------------ native format

VARIANT_NOTES = {
    "constrained": "The chapter's reparameterization (MATH.md 5.1): 13 coordinates q1..q13 in the "
                   "chapter's order, the 6 constraints of eq. (37) (q1..q5 = c_i q7 with Holzbaur's "
                   "slopes, b_i = 0; q8 = -q6), 7 degrees of freedom, no undo rotations.",
    "simple": "The same chain with the shoulder girdle not coupled to the glenohumeral motion: "
              "q1..q5 locked at 0, q8 = -q6 kept (MATH.md 5.3, last paragraph); 8 unlocked "
              "coordinates, 1 constraint, 7 degrees of freedom.",
    "holzbaur": "Holzbaur et al. (2005)'s topology with its undo rotations (unrotscap, unrothum) "
                "and its 13 couplings; hand and fingers rigid (the hand is the capitate with the "
                "carpals, metacarpals and locked fingers); MoBL 2016 inertias. The anatomical "
                "reference for the other two variants.",
}


def native(model, note):
    """The neutral dicts above in the native format (docs/model-format.md)."""
    def frame(t):
        return {"translation": list(t), "rotation_xyz": [0.0, 0.0, 0.0]}

    joints = []
    for j in model["joints"]:
        axes = []
        for k, a in enumerate(j["axes"]):
            axes.append({"type": "rotation" if k < 3 else "translation", "axis": a["axis"],
                         "coordinates": a["coordinates"], "function": a["function"]})
        joints.append({"name": j["name"], "type": "custom", "parent": j["parent"],
                       "child": j["child"], "in_parent": frame(j["location_in_parent"]),
                       "in_child": frame(j["location_in_child"]),
                       "coordinates": j["coordinates"], "axes": axes})
    coords = [{"name": c["name"], "motion": c["motion"], "range": c["range"],
               "default_value": c["default_value"], "default_speed": c["default_speed"],
               "locked": c["locked"], "clamped": c["clamped"]} for c in model["coordinates"]]
    couplings = [dict(cp, active=True) for cp in model["couplings"]]
    return {"name": "shoulder_desapio13", "metadata": {"variant": note},
            "gravity": model["gravity"], "bodies": model["bodies"], "joints": joints,
            "coordinates": coords, "couplings": couplings,
            "wrap_objects": model["wrap_objects"], "muscles": model["muscles"]}

# ------------------------------------------------------------ kinematics
# A small forward-kinematics evaluator used only by --measure (pose
# differences reported in docs/models.md); the C test recomputes them through
# the compiled Simbody system.

def normalize(v):
    n = math.sqrt(sum(x * x for x in v))
    return [x / n for x in v]


def rot(axis_, angle):
    x, y, z = normalize(axis_)
    c, s = math.cos(angle), math.sin(angle)
    C = 1 - c
    return [[c + x * x * C, x * y * C - z * s, x * z * C + y * s],
            [y * x * C + z * s, c + y * y * C, y * z * C - x * s],
            [z * x * C - y * s, z * y * C + x * s, c + z * z * C]]


def mm(A, B):
    return [[sum(A[i][k] * B[k][j] for k in range(3)) for j in range(3)] for i in range(3)]


def mv(A, v):
    return [sum(A[i][k] * v[k] for k in range(3)) for i in range(3)]


def feval(fn, x):
    if fn["type"] == "constant":
        return fn["value"]
    if fn["type"] == "linear":
        return fn["coefficients"][0] * x + fn["coefficients"][1]
    if fn["type"] == "simm_spline":
        return simm(fn["x"], fn["y"], x)
    raise ValueError(fn["type"])


def simm(xs, ys, x):
    """OpenSim's SimmSpline: the Forsythe-Malcolm-Moler cubic spline (end
    third derivatives from divided differences; with 3 knots they are 0),
    linear extrapolation with the end slopes."""
    n = len(xs)
    b, c, d = [0.0] * n, [0.0] * n, [0.0] * n
    nm1 = n - 1
    if n < 3:
        s_ = (ys[1] - ys[0]) / (xs[1] - xs[0])
        return ys[0] + s_ * (x - xs[0])
    d[0] = xs[1] - xs[0]
    c[1] = (ys[1] - ys[0]) / d[0]
    for i in range(1, nm1):
        d[i] = xs[i + 1] - xs[i]
        b[i] = 2.0 * (d[i - 1] + d[i])
        c[i + 1] = (ys[i + 1] - ys[i]) / d[i]
        c[i] = c[i + 1] - c[i]
    b[0] = -d[0]
    b[nm1] = -d[n - 2]
    c[0] = c[nm1] = 0.0
    if n > 3:
        c[0] = c[2] / (xs[3] - xs[1]) - c[1] / (xs[2] - xs[0])
        c[nm1] = c[n - 2] / (xs[nm1] - xs[n - 3]) - c[n - 3] / (xs[n - 2] - xs[n - 4])
        c[0] = c[0] * d[0] * d[0] / (xs[3] - xs[0])
        c[nm1] = -c[nm1] * d[n - 2] * d[n - 2] / (xs[nm1] - xs[n - 4])
    for i in range(1, n):
        t = d[i - 1] / b[i - 1]
        b[i] -= t * d[i - 1]
        c[i] -= t * c[i - 1]
    c[nm1] /= b[nm1]
    for i in range(n - 2, -1, -1):
        c[i] = (c[i] - d[i] * c[i + 1]) / b[i]
    b[nm1] = (ys[nm1] - ys[n - 2]) / d[n - 2] + d[n - 2] * (c[n - 2] + 2.0 * c[nm1])
    for i in range(nm1):
        b[i] = (ys[i + 1] - ys[i]) / d[i] - d[i] * (c[i + 1] + 2.0 * c[i])
        d[i] = (c[i + 1] - c[i]) / d[i]
        c[i] = 3.0 * c[i]
    c[nm1] = 3.0 * c[nm1]
    d[nm1] = d[n - 2]
    if x <= xs[0]:
        return ys[0] + b[0] * (x - xs[0])
    if x >= xs[nm1]:
        return ys[nm1] + b[nm1] * (x - xs[nm1])
    k = 0
    while x > xs[k + 1]:
        k += 1
    dx = x - xs[k]
    return ys[k] + dx * (b[k] + dx * (c[k] + dx * d[k]))


def poses(model, q):
    """Ground poses (R, p) of every body for coordinate values q (dict)."""
    out = {"ground": ([[1, 0, 0], [0, 1, 0], [0, 0, 1]], [0.0, 0.0, 0.0])}
    for j in model["joints"]:  # joints are listed parent before child
        Rp, pp = out[j["parent"]]
        R = [[1, 0, 0], [0, 1, 0], [0, 0, 1]]
        for a in j["axes"][:3]:
            ang = feval(a["function"], q[a["coordinates"][0]] if a["coordinates"] else 0.0)
            R = mm(R, rot(a["axis"], ang))
        t = list(j["location_in_parent"])
        for a in j["axes"][3:]:  # translations, in the parent frame
            v = feval(a["function"], q[a["coordinates"][0]] if a["coordinates"] else 0.0)
            t = [t[i] + v * a["axis"][i] for i in range(3)]
        p = mv(Rp, t)
        pos = [pp[i] + p[i] for i in range(3)]
        Rc = mm(Rp, R)
        # child origin = joint origin - Rc * location_in_child
        lc = mv(Rc, j["location_in_child"])
        out[j["child"]] = (Rc, [pos[i] - lc[i] for i in range(3)])
    return out


def assemble(model, qind):
    q = dict(qind)
    for c in model["coordinates"]:
        if c["locked"]:
            q[c["name"]] = c["default_value"]
    for cp in model["couplings"]:
        q[cp["dependent"]] = feval(cp["function"], q[cp["independent"][0]])
    return q


def rot_angle(Ra, Rb):
    D = mm(Ra, [list(r) for r in zip(*Rb)])
    tr = max(-1.0, min(3.0, D[0][0] + D[1][1] + D[2][2]))
    return math.acos(max(-1.0, min(1.0, (tr - 1) / 2)))


# The sample grid of the 7 independent coordinates (degrees), shared with
# tests/test_shoulder_model.c.
GRID = [("elv_angle", [-90, -45, 0, 45, 90, 130]),
        ("shoulder_elv", [0, 30, 60, 90, 120, 150, 180]),
        ("shoulder_rot", [-90, -35, 20]),
        ("elbow_flexion", [0, 65, 130]),
        ("pro_sup", [-90, 0, 90]),
        ("deviation", [-10, 0, 12, 25]),
        ("flexion", [-70, 0, 70])]
COMPARED = ["clavicle", "scapula", "humerus", "ulna", "radius", "hand", "hand/radius"]


def relative(A, B):
    """Pose of B in A's frame."""
    Ra, pa = A
    Rb, pb = B
    RaT = [list(r) for r in zip(*Ra)]
    return mm(RaT, Rb), mv(RaT, [pb[i] - pa[i] for i in range(3)])


def point_positions(model, pose, q):
    """Ground position of every path point (conditional ones whether active or
    not): [(muscle, point, [x, y, z], active)]."""
    out = []
    for m in model["muscles"]:
        for pt in m["path_points"]:
            active = True
            if pt.get("type") == "conditional":
                active = pt["range"][0] <= q[pt["coordinate"]] <= pt["range"][1]
            if pt.get("type") == "moving":
                loc = [feval(pt[c]["function"], q[pt[c]["coordinate"]]) for c in "xyz"]
            else:
                loc = pt["location"]
            R, o = pose[pt["body"]]
            g = mv(R, loc)
            out.append((m["name"], pt["name"], [o[i] + g[i] for i in range(3)], active))
    return out


def polylines(points):
    """Length of each muscle's polyline through its active points (no
    wrapping): {muscle: length}."""
    out, last = {}, {}
    for m, _, x, active in points:
        if not active:
            continue
        if m in last:
            out[m] = out.get(m, 0.0) + math.dist(last[m], x)
        last[m] = x
    return out


# The grid of the path-point comparison: GRID without the wrist, which no
# path point of these muscles depends on (1134 poses).
POINT_GRID = GRID[:5]


def measure_points(a, b):
    """Distances between the ground positions of the same path point in
    variants a and b over POINT_GRID: per muscle [max, sum of squares, count]
    and over all points."""
    import itertools
    stats = {m["name"]: [0.0, 0.0, 0, 0.0, 0.0, 0] for m in a["muscles"]}
    stats["all points"] = [0.0, 0.0, 0, 0.0, 0.0, 0]
    for vals in itertools.product(*[v for _, v in POINT_GRID]):
        qind = {name: math.radians(v) for (name, _), v in zip(POINT_GRID, vals)}
        qind.update(deviation=0.0, flexion=0.0)
        qa, qb = assemble(a, qind), assemble(b, qind)
        pa = point_positions(a, poses(a, qa), qa)
        pb = point_positions(b, poses(b, qb), qb)
        for (ma, na, xa, _), (mb, nb, xb, _) in zip(pa, pb):
            assert (ma, na) == (mb, nb)
            d = math.dist(xa, xb)
            for key in (ma, "all points"):
                s = stats[key]
                s[0] = max(s[0], d)
                s[1] += d * d
                s[2] += 1
        la, lb = polylines(pa), polylines(pb)
        for mname in la:
            d = abs(la[mname] - lb[mname])
            for key in (mname, "all points"):
                s = stats[key]
                s[3] = max(s[3], d)
                s[4] += d * d
                s[5] += 1
    return stats


def measure(a, b):
    import itertools
    stats = {n: [0.0, 0.0, 0.0, 0.0, 0] for n in COMPARED}  # max dp, sum dp^2, max angle, sum ang^2, n
    worst = {}
    for vals in itertools.product(*[v for _, v in GRID]):
        qind = {name: math.radians(v) for (name, _), v in zip(GRID, vals)}
        pa = poses(a, assemble(a, qind))
        pb = poses(b, assemble(b, qind))
        pa["hand/radius"] = relative(pa["radius"], pa["hand"])  # the wrist alone
        pb["hand/radius"] = relative(pb["radius"], pb["hand"])
        for n in COMPARED:
            Ra, xa = pa[n]
            Rb, xb = pb[n]
            dp = math.dist(xa, xb)
            da = rot_angle(Ra, Rb)
            s = stats[n]
            if dp > s[0]:
                worst[n] = vals
            s[0] = max(s[0], dp)
            s[1] += dp * dp
            s[2] = max(s[2], da)
            s[3] += da * da
            s[4] += 1
    return stats, worst


def compact_number_arrays(text):
    """Arrays of numbers on one line (vectors, knots), the rest indented."""
    import re
    return re.sub(r"\[\s*(-?[0-9][-0-9.eE+]*(?:,\s*-?[0-9][-0-9.eE+]*)*)\s*\]",
                  lambda m: "[" + ", ".join(v.strip() for v in m.group(1).split(",")) + "]", text)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    here = os.path.dirname(os.path.abspath(__file__))
    ap.add_argument("--out", default=os.path.join(here, "..", "models", "shoulder_desapio13.json"))
    ap.add_argument("--measure", action="store_true",
                    help="print the constrained/simple vs holzbaur pose differences")
    ap.add_argument("--points-only", action="store_true",
                    help="with --measure: only the path-point table")
    ap.add_argument("--osim", default=os.path.join(here, "..", "..", "shared", "data",
                                                   "holzbaur2005_upper_limb", "upper_limb.osim"),
                    help="Holzbaur's upper_limb.osim, read for the muscles")
    args = ap.parse_args()
    part = muscle_part(Osim(args.osim))
    variants = {"constrained": with_muscles(chapter_variant(False), part),
                "simple": with_muscles(chapter_variant(True), part),
                "holzbaur": with_muscles(holzbaur_variant(), part)}
    if args.measure:
        for v in ("constrained", "simple"):
            stats = measure_points(variants[v], variants["holzbaur"])
            print(f"{v} vs holzbaur over {stats['all points'][5] // len(variants[v]['muscles'])} "
                  "poses: path points' ground positions, via-point polyline lengths (mm):")
            for n, s in stats.items():
                print(f"  {n:11s} points: max {1000 * s[0]:7.2f}  RMS {1000 * math.sqrt(s[1] / s[2]):7.2f}"
                      f"   polyline: max {1000 * s[3]:7.2f}  RMS {1000 * math.sqrt(s[4] / s[5]):7.2f}")
        if args.points_only:
            return 0
        for v in ("constrained", "simple"):
            stats, worst = measure(variants[v], variants["holzbaur"])
            print(f"{v} vs holzbaur over {stats['humerus'][4]} grid poses:")
            for n in COMPARED:
                s = stats[n]
                print(f"  {n:11s} origin: max {1000 * s[0]:8.2f} mm  RMS {1000 * math.sqrt(s[1] / s[4]):8.2f} mm"
                      f"   orientation: max {math.degrees(s[2]):7.2f} deg  RMS {math.degrees(math.sqrt(s[3] / s[4])):7.2f} deg"
                      f"   (worst at {worst.get(n)})")
        return 0
    doc = {"format": "tlbf-model-1", "metadata": METADATA, "default_variant": "constrained",
           "variants": {
               "constrained": native(variants["constrained"], VARIANT_NOTES["constrained"]),
               # simple = constrained with other coordinates and couplings
               "simple": dict({"base": "constrained"},
                              **{k: v for k, v in native(variants["simple"], VARIANT_NOTES["simple"]).items()
                                 if k in ("name", "metadata", "coordinates", "couplings")}),
               "holzbaur": native(variants["holzbaur"], VARIANT_NOTES["holzbaur"]),
           }}
    with open(args.out, "w") as f:
        f.write(compact_number_arrays(json.dumps(doc, indent=1)))
        f.write("\n")
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
