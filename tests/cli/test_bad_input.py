"""The CLI over a table of bad inputs: each gets a non-zero exit, exactly one ``error:`` line on
stderr (Taichi's banner and ``warning:`` lines aside), no traceback, and leaves the folder it ran
in as it was.

Every case runs in a folder of its own holding the inputs it needs (``_make_files``), in this
process through ``cmn_taichi.cli.main``: its stderr read at the file descriptors, with the Python
warnings and log records a process would print there (pytest otherwise keeps them), and Taichi
initialised once for the session (``taichi_once``). A few cases (``IN_PROCESSES``), one or two per
command and kind of failure, also run as real ``python -m cmn_taichi`` processes, for what only
a process shows: its exit status, a stderr free of tracebacks from import to exit, and Taichi's
banner kept off stdout.
"""

from __future__ import annotations

import argparse
import gzip
import hashlib
import json
import logging
import os
import shutil
import subprocess
import sys
import traceback
import warnings
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pytest

from cmn_taichi.cli import main
from cmn_taichi.perception.checkpoint import BUNDLED

HOUSE = str(Path(__file__).resolve().parents[2] / "meshes" / "test_01.glb")
QUICK = ["--episodes", "1", "--mpp", "0.5", "--method", "rnd"]
MODEL_03 = str(BUNDLED / "local_occupancy_mpp0.3.pt")

# (id, arguments after `python -m cmn_taichi`, the words the error line must hold)
CASES = [
    # --- mesh files
    ("missing mesh", ["maps", "missing.glb", "--out", "m"], "not found"),
    ("corrupt navmesh", ["maps", "junk.navmesh", "--out", "m"], "not a Habitat navmesh"),
    ("missing navmesh", ["maps", HOUSE, "--navmesh", "none.navmesh", "--out", "m"], "not found"),
    (
        "navmesh and no navmesh",
        ["maps", HOUSE, "--navmesh", "junk.navmesh", "--no-navmesh", "--out", "m"],
        "not allowed with",
    ),
    ("a folder as mesh", ["maps", "folder", "--out", "m"], "is a folder"),
    ("maps into an evaluation", ["maps", HOUSE, "--out", "evaluated"], "holds an evaluation"),
    (
        "navigate into a dataset",
        ["navigate", "--task", "CG", "--out", "rendered"],
        "holds a dataset (manifest.json)",
    ),
    (
        "houses into a reproduction",
        ["houses", "generate", "--split", "val", "--out", "reproduced"],
        "holds a reproduction",
    ),
    ("empty glb", ["maps", "empty.glb", "--out", "m"], "cannot read mesh"),
    ("20-byte glb", ["maps", "short.glb", "--out", "m"], "cannot read mesh"),
    ("garbage obj", ["maps", "garbage.obj", "--out", "m"], "mesh"),
    ("garbage ply", ["maps", "garbage.ply", "--out", "m"], "mesh"),
    ("unsupported format", ["maps", "room.stl", "--out", "m"], "maps reads meshes"),
    (
        "unsupported mesh to render",
        ["render", "room.stl", "--pose", "1,1,0", "--out", "r.png"],
        "unsupported mesh format",
    ),
    ("a picture as a map", ["maps", "map.jpg"], "maps reads meshes"),
    ("gltf without its bin", ["maps", "nobin.gltf", "--out", "m"], "needs missing.bin"),
    ("house in millimetres", ["maps", "mm.ply", "--out", "m"], "--units mm"),
    ("box seen from outside", ["maps", "box.ply", "--up", "z", "--out", "m"], "no floor"),
    ("walls without a floor", ["maps", "walls.obj", "--up", "z", "--out", "m"], "no floor"),
    ("unknown house name", ["houses", "show", "nosuch", "--out", "x.png"], "no house named"),
    (
        "render a missing mesh",
        ["render", "missing.glb", "--pose", "1,1,0", "--out", "r.png"],
        "not found",
    ),
    (
        "evaluate a missing mesh",
        ["evaluate", "missing.glb", *QUICK, "--out", "e"],
        "not found",
    ),
    (
        "evaluate a corrupt mesh",
        ["evaluate", "empty.glb", *QUICK, "--out", "e"],
        "cannot read mesh",
    ),
    # --- coarse-map options
    ("mpp 100: no free cell", ["maps", HOUSE, "--mpp", "100", "--out", "m"], "no free cell"),
    ("mpp finer than the metric map", ["maps", HOUSE, "--mpp", "0.01", "--out", "m"], "finer"),
    ("mpp nan", ["maps", HOUSE, "--mpp", "nan", "--out", "m"], "positive"),
    ("mpp inf", ["maps", HOUSE, "--mpp", "inf", "--out", "m"], "positive"),
    ("mpp negative", ["maps", HOUSE, "--mpp", "-0.3", "--out", "m"], "positive"),
    ("mpp zero", ["maps", HOUSE, "--mpp", "0", "--out", "m"], "positive"),
    ("mpp not a number", ["maps", HOUSE, "--mpp", "abc", "--out", "m"], "not a list"),
    ("cell size nan", ["maps", HOUSE, "--cell-size", "nan", "--out", "m"], "finite"),
    ("cell size zero", ["maps", HOUSE, "--cell-size", "0", "--out", "m"], "above 0"),
    ("cell size negative", ["maps", HOUSE, "--cell-size", "-1", "--out", "m"], "above 0"),
    ("floor height nan", ["maps", HOUSE, "--floor-height", "nan", "--out", "m"], "finite"),
    ("unknown up axis", ["maps", HOUSE, "--up", "w", "--out", "m"], "invalid choice"),
    ("unknown units", ["maps", HOUSE, "--units", "inch", "--out", "m"], "invalid choice"),
    (
        "threshold above 1",
        ["maps", HOUSE, "--coarse-method", "area", "--threshold", "2", "--out", "m"],
        "at most 1",
    ),
    (
        "threshold with point maps",
        ["maps", HOUSE, "--threshold", "0.3", "--out", "m"],
        "--coarse-method area",
    ),
    ("anchor not a point", ["maps", HOUSE, "--anchor", "abc", "--out", "m"], "--anchor"),
    ("anchor nan", ["maps", HOUSE, "--anchor", "nan,nan", "--out", "m"], "finite"),
    ("anchor inside the house", ["maps", HOUSE, "--anchor", "5,3", "--out", "m"], "north-west"),
    # --- output paths
    ("maps into a file", ["maps", HOUSE, "--out", "afile"], "is a file"),
    ("maps under a file", ["maps", HOUSE, "--out", "afile/sub"], "afile is a file"),
    ("maps without --out", ["maps", HOUSE], "--out"),
    ("figure that is not png", ["houses", "show", "test_00", "--out", "x.txt"], ".png"),
    (
        "figure under a file",
        ["houses", "show", "test_00", "--out", "afile/x.png"],
        "afile is a file",
    ),
    (
        "figure over an existing file",
        ["houses", "show", "test_00", "--out", "exists.png"],
        "--force",
    ),
    (
        "generate into a file",
        ["houses", "generate", "--split", "val", "--out", "afile"],
        "is a file",
    ),
    (
        "generate over a foreign house",
        ["houses", "generate", "--split", "val", "--out", "foreign"],
        "--force",
    ),
    ("render without an image suffix", ["render", "--pose", "1,1,0", "--out", "noext"], ".png"),
    ("render into a folder", ["render", "--pose", "1,1,0", "--out", "folder.png"], "folder"),
    (
        "render under a file",
        ["render", "--pose", "1,1,0", "--out", "afile/r.png"],
        "afile is a file",
    ),
    ("evaluate into a file", ["evaluate", HOUSE, *QUICK, "--out", "afile"], "is a file"),
    (
        "evaluate into a foreign folder",
        ["evaluate", HOUSE, *QUICK, "--out", "folder"],
        "not empty",
    ),
    # --- map files
    ("npy without a sidecar or mpp", ["maps", "bare.npy"], "--mpp"),
    ("not an npy", ["maps", "fake.npy", "--mpp", "0.3"], "map"),
    ("zero-byte npy", ["maps", "zero.npy", "--mpp", "0.3"], "cannot read map"),
    ("object npy", ["maps", "objects.npy", "--mpp", "0.3"], "map"),
    ("3-d npy", ["maps", "cube.npy", "--mpp", "0.3"], "map"),
    ("empty npy", ["maps", "empty.npy", "--mpp", "0.3"], "map"),
    ("all-occupied npy", ["maps", "full.npy", "--mpp", "0.3"], "no free cell"),
    ("unreadable png", ["maps", "garbage.png", "--mpp", "0.3"], "map"),
    ("sidecar with negative cells", ["maps", "negcell.npy"], "positive cells"),
    ("sidecar of another shape", ["maps", "wrongshape.npy"], "sidecar says"),
    ("sidecar disagreeing with --mpp", ["maps", "placed.npy", "--mpp", "0.5"], "--mpp 0.4"),
    ("ros yaml without its image", ["maps", "noimage.yaml"], "map"),
    ("ros yaml that is not yaml", ["maps", "garbage.yaml"], "map"),
    ("ros yaml of aliases (billion laughs)", ["maps", "laughs.yaml"], "holds an alias"),
    ("ros yaml resolution true", ["maps", "booly.yaml"], "resolution must be a number"),
    ("ros yaml image a pipe", ["maps", "piped.yaml"], "not a regular file"),
    ("ros yaml a pipe itself", ["maps", "pipe.yaml"], "not a regular file"),
    ("ros yaml of 2 MB", ["maps", "huge.yaml"], "larger than the 1,000,000 bytes"),
    (
        "metric map inflated negative",
        ["maps", "placed.npy", "--metric", "--inflate", "-1", "--out", "m"],
        "at least 0",
    ),
    # --- render options
    ("pose not numbers", ["render", "--pose", "abc", "--out", "r.png"], "--pose"),
    ("pose of two values", ["render", "--pose", "1,2", "--out", "r.png"], "--pose"),
    (
        "threads zero",
        ["render", "--pose", "1,1,0", "--threads", "0", "--out", "r.png"],
        "at least 1",
    ),
    (
        "threads negative",
        ["render", "--pose", "1,1,0", "--threads", "-1", "--out", "r.png"],
        "at least 1",
    ),
    (
        "size too small",
        ["render", "--pose", "1,1,0", "--size", "3", "--out", "r.png"],
        "at least 8",
    ),
    ("fov nan", ["render", "--pose", "1,1,0", "--fov", "nan", "--out", "r.png"], "finite"),
    (
        "camera height nan",
        ["render", "--pose", "1,1,0", "--camera-height", "nan", "--out", "r.png"],
        "finite",
    ),
    (
        "unknown arch",
        ["render", "--pose", "1,1,0", "--arch", "tpu", "--out", "r.png"],
        "invalid choice",
    ),
    # --- evaluate options
    ("unknown method", ["evaluate", "--method", "cmn,slam", "--out", "e"], "unknown method"),
    ("episodes zero", ["evaluate", "--episodes", "0", "--out", "e"], "at least 1"),
    (
        "mcse lagged",
        ["evaluate", "--method", "mcse", "--lagged-update", *QUICK[:2], "--out", "e"],
        "lagged update",
    ),
    (
        "navmesh without one mesh",
        ["evaluate", "--navmesh", "junk.navmesh", *QUICK, "--out", "e"],
        "exactly one HOUSE",
    ),
    (
        "missing episodes file",
        ["evaluate", "--episodes-file", "none.json.gz", *QUICK, "--out", "e"],
        "episodes file not found",
    ),
    (
        "episodes file not json",
        ["evaluate", "--episodes-file", "garbage.obj", *QUICK, "--out", "e"],
        "cannot read episodes file",
    ),
    (
        "episodes of a missing scene",
        ["evaluate", "--episodes-file", "lost.json.gz", *QUICK, "--out", "e"],
        "not found under",
    ),
    (
        "episodes file that inflates to 70 MB",
        ["evaluate", "--episodes-file", "inflating.json.gz", *QUICK, "--out", "e"],
        "inflates to more than",
    ),
    (
        "episodes file of a zero rotation",
        ["evaluate", "--episodes-file", "zero_rotation.json", *QUICK, "--out", "e"],
        "length 0",
    ),
    (
        "episodes file of a NaN geodesic distance",
        ["evaluate", "--episodes-file", "nan_distance.json", *QUICK, "--out", "e"],
        "episode 0 is not a PointNav episode",
    ),
    (
        "episodes file of a negative geodesic distance",
        ["evaluate", "--episodes-file", "negative_distance.json", *QUICK, "--out", "e"],
        "geodesic_distance -2 < 0",
    ),
    (
        "episodes file whose info is a list",
        ["evaluate", "--episodes-file", "info_list.json", *QUICK, "--out", "e"],
        "info is a JSON object",
    ),
    (
        "episodes file of numbers",
        ["evaluate", "--episodes-file", "numbers.json", *QUICK, "--out", "e"],
        "an episode is a JSON object",
    ),
    (
        "episodes file nested deeply",
        ["evaluate", "--episodes-file", "deep.json", *QUICK, "--out", "e"],
        "nested too deeply",
    ),
    (
        "episodes file of a wildcard scene",
        ["evaluate", "--episodes-file", "wildcard.json", *QUICK, "--out", "e"],
        "wildcards are not expanded",
    ),
    (
        "episodes file and a mesh",
        ["evaluate", "--episodes-file", "lost.json.gz", HOUSE, *QUICK, "--out", "e"],
        "names its own scenes",
    ),
    ("episodes negative", ["evaluate", "--episodes", "-3", "--out", "e"], "at least 1"),
    ("seed negative", ["evaluate", "--seed", "-5", "--out", "e"], "at least 0"),
    ("tree depth 14", ["evaluate", "--tree-depth", "14", "--out", "e"], "leaves per step"),
    ("tree depth zero", ["evaluate", "--tree-depth", "0", "--out", "e"], "at least 1"),
    ("evaluate mpp nan", ["evaluate", "--mpp", "nan", "--out", "e"], "positive"),
    ("evaluate mpp list with a word", ["evaluate", "--mpp", "0.4,abc", "--out", "e"], "not a list"),
    ("unknown task", ["evaluate", "--task", "XX", "--out", "e"], "invalid choice"),
    ("unknown likelihood", ["evaluate", "--likelihood", "fuzzy", "--out", "e"], "invalid choice"),
    (
        "map origin without a map",
        ["evaluate", "--map-origin", "1,2", "--out", "e"],
        "give the map too",
    ),
    (
        "map origin nan",
        [
            "evaluate",
            HOUSE,
            "--mpp",
            "0.4",
            "--coarse-map",
            "placed.npy",
            "--map-origin",
            "nan,nan",
            "--out",
            "e",
        ],
        "finite",
    ),
    (
        "coarse map at another mpp",
        ["evaluate", HOUSE, *QUICK, "--coarse-map", "placed.npy", "--out", "e"],
        "--mpp 0.4",
    ),
    ("evaluate without --out", ["evaluate"], "--out"),
    # --- dataset options
    ("dataset of no samples", ["dataset", "--samples", "0", "--out", "d"], "at least 1"),
    ("dataset mpp nan", ["dataset", "--mpp", "nan", "--out", "d"], "finite"),
    ("dataset of the all split", ["dataset", "--split", "all", "--out", "d"], "invalid choice"),
    ("dataset into a file", ["dataset", "--samples", "2", "--out", "afile"], "is a file"),
    (
        "dataset over a foreign folder",
        ["dataset", "--samples", "2", "--out", "folder"],
        "not empty",
    ),
    # --- train, models, predict
    ("train to a text file", ["train", "--out", "m.txt"], "must name a .pt file"),
    ("train no epochs", ["train", "--epochs", "0", "--out", "m.pt"], "at least 1"),
    ("train bad seeds", ["train", "--seeds", "a,b", "--out", "m.pt"], "not a whole number"),
    ("train over a checkpoint", ["train", "--out", "exists.pt"], "--force"),
    (
        "train on another dataset",
        ["train", "--data", "otherdata", "--out", "m.pt"],
        "choose another --data",
    ),
    ("models of a junk file", ["models", "exists.pt"], "cannot read checkpoint"),
    ("models of a missing file", ["models", "missing.pt"], "no checkpoint at"),
    ("predict with nothing", ["predict", "--out", "p.png"], "give --pose"),
    (
        "predict with another MPP's model",
        ["predict", "--pose", "5,3,90", "--mpp", "0.4", "--model", MODEL_03, "--out", "p.png"],
        "not 0.4",
    ),
    (
        "predict with no model of the MPP",
        ["predict", "--pose", "5,3,90", "--mpp", "0.7", "--out", "p.png"],
        "no local-occupancy model for MPP 0.7",
    ),
    (
        "predict an unreadable image",
        ["predict", "--panorama", "map.jpg", "--out", "p.png"],
        "cannot read image",
    ),
    (
        "predict a missing image",
        ["predict", "--panorama", "nope.png", "--out", "p.png"],
        "image not found",
    ),
    (
        "predict at an oblique heading",
        ["predict", "--pose", "5,3,45", "--out", "p.png"],
        "one of four headings",
    ),
    (
        "predict outside the house",
        ["predict", HOUSE, "--pose", "-50,3,0", "--out", "p.png"],
        "off the house's navigable space",
    ),
    (
        "predict with a bad view order",
        ["predict", "--panorama", "map.jpg", "--order", "front,front,back,right", "--out", "p.png"],
        "each of front, left, back, right once",
    ),
    ("predict to a jpeg", ["predict", "--pose", "5,3,90", "--out", "p.jpg"], "must end in .png"),
    # --- Task CI
    (
        "CI with another MPP's model",
        [
            "evaluate",
            "--task",
            "CI",
            HOUSE,
            *QUICK[:4],
            "--method",
            "cmn",
            "--model",
            "wrongmodels",
            "--out",
            "e",
        ],
        "not 0.5",
    ),  # fmt: skip
    (
        "CI with no model of the MPP",
        [
            "evaluate",
            "--task",
            "CI",
            HOUSE,
            *QUICK[:4],
            "--method",
            "cmn",
            "--model",
            "folder",
            "--out",
            "e",
        ],
        "no local-occupancy model for MPP 0.5",
    ),  # fmt: skip
    (
        "CI on a metric map",
        ["evaluate", "--task", "CI", "--metric-map", "placed.npy", *QUICK, "--out", "e"],
        "needs a mesh",
    ),
    (
        "CI with rmn-matched",
        [
            "evaluate",
            "--task",
            "CI",
            HOUSE,
            *QUICK[:4],
            "--method",
            "rmn-matched",
            "--out",
            "e",
        ],
        "no Task CI form",
    ),  # fmt: skip
    (
        "CI with the exact likelihood",
        [
            "evaluate",
            "--task",
            "CI",
            HOUSE,
            *QUICK[:4],
            "--method",
            "cmn",
            "--likelihood",
            "exact",
            "--out",
            "e",
        ],
        "scores grid observations",
    ),  # fmt: skip
    (
        "models for Task CG",
        ["evaluate", HOUSE, *QUICK, "--model", "folder", "--out", "e"],
        "serves the image tasks",
    ),
    # --- navigate (on test_01, whose MPP 0.5 map has a wall along row 7 but for column 7)
    ("navigate a missing mesh", ["navigate", "missing.glb"], "not found"),
    ("navigate a corrupt mesh", ["navigate", "empty.glb"], "cannot read mesh"),
    ("navigate an unsupported mesh", ["navigate", "room.stl"], "unsupported mesh"),
    ("navigate a mesh of no triangles", ["navigate", "points.obj"], "no triangles"),
    ("navigate a mesh with no floor", ["navigate", "walls.obj", "--up", "z"], "no floor"),
    (
        "navigate a map with no free cell",
        ["navigate", HOUSE, "--coarse-map", "full.npy", "--mpp", "0.5"],
        "no free cell",
    ),
    (
        "navigate a missing coarse map",
        ["navigate", HOUSE, "--coarse-map", "missing.npy", "--mpp", "0.5"],
        "not found",
    ),
    (
        "navigate a corrupt coarse map",
        ["navigate", HOUSE, "--coarse-map", "fake.npy", "--mpp", "0.5"],
        "fake.npy",
    ),
    (
        "navigate with no way to the goal",
        [
            "navigate",
            HOUSE,
            "--coarse-map",
            "split.npy",
            "--task",
            "CG",
            "--start",
            "4.2675,7.5725,0",
            "--goal",
            "2.2675,5.0725",
        ],
        "no path on the coarse map joins",
    ),  # fmt: skip
    (
        "navigate to a goal the map cuts off",
        [
            "navigate",
            HOUSE,
            "--coarse-map",
            "split.npy",
            "--task",
            "CG",
            "--goal",
            "2.2675,5.0725",
            "--goal-cell",
            "5,9",
        ],
        "not both",
    ),  # fmt: skip
    (
        "navigate from inside a wall",
        ["navigate", HOUSE, "--mpp", "0.5", "--start", "1.2675,6.5725,0"],
        "start (1.2675, 6.5725) is not on navigable space",
    ),
    (
        "navigate from off the map",
        ["navigate", HOUSE, "--mpp", "0.5", "--start", "-40,100,90"],
        "not on navigable space",
    ),
    (
        "navigate to a goal inside a wall",
        ["navigate", HOUSE, "--mpp", "0.5", "--goal", "3.0,6.6"],
        "goal (3, 6.6) is not on navigable space",
    ),
    (
        "navigate to a goal cell off the map",
        ["navigate", HOUSE, "--mpp", "0.5", "--goal-cell", "40,2"],
        "off the map (22 rows x 15 columns)",
    ),
    (
        "navigate to an occupied goal cell",
        ["navigate", HOUSE, "--mpp", "0.5", "--goal-cell", "7,3"],
        "occupied",
    ),
    (
        "navigate facing between headings",
        ["navigate", HOUSE, "--start", "4.2675,7.5725,45"],
        "0, 90, 180 or 270",
    ),
    ("navigate at MPP 0", ["navigate", "--mpp", "0"], "at least 0.05"),
    ("navigate at MPP -0.3", ["navigate", "--mpp", "-0.3"], "at least 0.05"),
    ("navigate at an absurd MPP", ["navigate", "--mpp", "50"], "at most 2"),
    (
        "navigate with another MPP's model",
        ["navigate", HOUSE, "--mpp", "0.5", "--model", MODEL_03],
        "predicts the local occupancy of MPP 0.3",
    ),
    ("navigate with a corrupt model", ["navigate", "--model", "exists.pt"], "exists.pt"),
    ("navigate with an unknown method", ["navigate", "--method", "mcl"], "invalid choice"),
    ("navigate an unknown task", ["navigate", "--task", "XY"], "invalid choice"),
    (
        "navigate CI on a metric map",
        ["navigate", "--metric-map", "placed.npy", "--task", "CI"],
        "needs a mesh",
    ),
    ("navigate into a file", ["navigate", "--out", "afile"], "is a file"),
    (
        "navigate over earlier outputs",
        ["navigate", HOUSE, "--out", "earlier", "--task", "CG"],
        "earlier/episode_000.json exists (and 1 more); pass --force",
    ),
    # --- maps import (hand-drawn maps)
    ("import a missing image", ["maps", "import", "missing.jpg", "--out", "g.npy"], "not found"),
    ("import a broken image", ["maps", "import", "garbage.png", "--out", "g.npy"], "cannot read"),
    ("import a mesh as a drawing", ["maps", "import", "room.stl", "--out", "g.npy"], "unsupported"),
    ("import a blank sheet", ["maps", "import", "blank.png", "--out", "g.npy"], "no drawing found"),
    (
        "import with too few cells",
        ["maps", "import", "blank.png", "--out", "g.npy", "--cells", "2"],
        "at least 8",
    ),
    ("import to a png", ["maps", "import", "blank.png", "--out", "g.png"], "must end in .npy"),
    (
        "import over an existing grid",
        ["maps", "import", "blank.png", "--out", "full.npy"],
        "exists; pass --force",
    ),
    (
        "import with the preview as the grid",
        ["maps", "import", "blank.png", "--out", "g.npy", "--preview", "exists.png"],
        "exists; pass --force",
    ),
    ("import without --out", ["maps", "import", "blank.png"], "required: --out"),
    (
        "import with a sheet of three corners",
        ["maps", "import", "blank.png", "--out", "g.npy", "--sheet", "1,2,3,4,5,6"],
        "--sheet must be four corners",
    ),
    (
        "import with a crop that is no box",
        ["maps", "import", "blank.png", "--out", "g.npy", "--crop", "1,2,x,4"],
        "--crop must be X0,Y0,X1,Y1",
    ),
    (
        "import with a goal of one number",
        ["maps", "import", "blank.png", "--out", "g.npy", "--goal", "12"],
        "--goal must be X,Y",
    ),
    (
        "import with an ink threshold above 1",
        ["maps", "import", "blank.png", "--out", "g.npy", "--ink-threshold", "1.5"],
        "at most 1",
    ),
    (
        "import with a negative stroke width",
        ["maps", "import", "blank.png", "--out", "g.npy", "--stroke-width", "-3"],
        "must be above 0",
    ),
    (
        "import with a sheet beyond the photo",
        ["maps", "import", "blank.png", "--out", "g.npy", "--sheet", "0,0,900,0,900,300,0,300"],
        "outside the photo",
    ),
    ("sketch a house with no layout", ["houses", "sketch", "nosuch", "--out", "s"], "no generated"),
    # --- Task HD
    ("HD with an MPP", ["evaluate", "--task", "HD", "--mpp", "0.4", "--out", "e"], "drop --mpp"),
    ("HD on a mesh file", ["evaluate", "--task", "HD", HOUSE, "--out", "e"], "generated"),
    (
        "HD with a map of ones own",
        ["evaluate", "--task", "HD", "--metric-map", "placed.npy", "--out", "e"],
        "no map of your own",
    ),
    ("navigate a missing drawing", ["navigate", "--hand-drawn", "missing.jpg"], "not found"),
    ("navigate a broken drawing", ["navigate", "--hand-drawn", "garbage.png"], "cannot read"),
    ("navigate a blank drawing", ["navigate", "--hand-drawn", "blank.png"], "no drawing found"),
    (
        "navigate a drawing in Task CI",
        ["navigate", "--hand-drawn", "blank.png", "--task", "CI"],
        "that is Task HD",
    ),
    ("navigate with cells but no drawing", ["navigate", "--cells", "30"], "give the drawing"),
    ("navigate HD at an MPP", ["navigate", "--task", "HD", "--mpp", "0.4"], "drop --coarse-map"),
    (
        "navigate HD with a coarse option",
        ["navigate", "--task", "HD", "--coarse-method", "area"],
        "do not apply",
    ),
    ("navigate HD on a mesh file", ["navigate", "--task", "HD", HOUSE], "--hand-drawn"),
    # --- commands
    ("no command", [], "required"),
    ("unknown command", ["navigate-to-mars"], "invalid choice"),
]

# The cases that also run as real processes (each imports torch and Taichi: seconds apiece).
IN_PROCESSES = (
    "missing mesh",  # maps: a CmnError before any work
    "unknown command",  # argparse's own usage error and exit status
    "evaluate a corrupt mesh",  # evaluate: a mesh that cannot be read
    "navigate with no way to the goal",  # refused after Taichi is initialised (its banner)
    "predict with another MPP's model",  # torch reads a checkpoint
    "figure over an existing file",  # houses show
    "dataset into a file",
    "import a blank sheet",  # maps import: OpenCV reads the drawing
)


def _make_files(folder: Path) -> None:
    """The inputs the cases name, written by other tools than ours where they are meshes."""
    import cv2
    import trimesh

    from cmn_taichi.open3d_loader import import_open3d

    o3d = import_open3d()

    (folder / "folder").mkdir()
    (folder / "folder" / "something.txt").write_text("not an evaluation\n")
    for run, record in (("evaluated", "run.json"), ("rendered", "manifest.json")):
        (folder / run).mkdir()
        (folder / run / record).write_text("{}\n")
    (folder / "reproduced").mkdir()
    (folder / "reproduced" / "reproduction.json").write_text("{}\n")
    (folder / "folder.png").mkdir()
    (folder / "afile").write_text("a file\n")
    (folder / "exists.png").write_bytes(b"\x89PNG not really")
    (folder / "exists.pt").write_bytes(b"not a checkpoint")
    (folder / "otherdata" / "train_0.3").mkdir(parents=True)
    other = {"split": "train", "mpp": 0.3, "samples": 5, "seed": 9, "shards": []}
    (folder / "otherdata" / "train_0.3" / "manifest.json").write_text(json.dumps(other))
    (folder / "wrongmodels").mkdir()  # a model of MPP 0.3 under MPP 0.5's name
    (folder / "wrongmodels" / "local_occupancy_mpp0.5.pt").write_bytes(Path(MODEL_03).read_bytes())
    (folder / "empty.glb").write_bytes(b"")
    (folder / "short.glb").write_bytes(b"glTF\x02\x00\x00\x00" + bytes(12))
    (folder / "garbage.obj").write_text("this is not\nan obj file at all\n")
    (folder / "junk.navmesh").write_bytes(b"MSET? no, just forty bytes of something else.")
    lost = {
        "episodes": [
            {
                "scene_id": "gibson/Nowhere.glb",
                "start_position": [0, 0, 0],
                "start_rotation": [0, 0, 0, 1],
                "goals": [{"position": [1, 0, 1]}],
            }
        ]
    }
    (folder / "lost.json.gz").write_bytes(gzip.compress(json.dumps(lost).encode()))
    padding = " " * 70_000_000  # 70 MB of blanks gzip to about 70 kB
    (folder / "inflating.json.gz").write_bytes(
        gzip.compress(f'{{"episodes": []{padding}}}'.encode())
    )
    (episode,) = lost["episodes"]
    for name, changed in {
        "zero_rotation": {**episode, "start_rotation": [0, 0, 0, 0]},
        "nan_distance": {**episode, "info": {"geodesic_distance": float("nan")}},
        "negative_distance": {**episode, "info": {"geodesic_distance": -2}},
        "info_list": {**episode, "info": [1, 2]},
        "wildcard": {**episode, "scene_id": "*"},
    }.items():
        (folder / f"{name}.json").write_text(json.dumps({"episodes": [changed]}))
    (folder / "numbers.json").write_text('{"episodes": [1, 2, 3]}')
    (folder / "deep.json").write_text('{"episodes": ' + "[" * 100_000 + "]" * 100_000 + "}")
    (folder / "garbage.ply").write_bytes(b"ply\nformat nonsense\n")
    (folder / "room.stl").write_text("solid nothing\nendsolid\n")
    (folder / "map.jpg").write_bytes(b"\xff\xd8\xff\xe0 a photo")
    room = trimesh.creation.box([6.0, 4.0, 2.5])
    gltf = {"asset": {"version": "2.0"}, "buffers": [{"uri": "missing.bin", "byteLength": 96}]}
    (folder / "nobin.gltf").write_text(json.dumps(gltf))
    millimetres = room.copy()
    millimetres.vertices *= 1000.0
    millimetres.export(folder / "mm.ply")
    box = o3d.geometry.TriangleMesh.create_box(6.0, 4.0, 2.5)
    o3d.io.write_triangle_mesh(str(folder / "box.ply"), box)
    walls = [
        trimesh.creation.box([6.2, 0.1, 2.5], trimesh.transformations.translation_matrix(c))
        for c in ([3.0, -0.05, 1.25], [3.0, 4.05, 1.25])
    ] + [
        trimesh.creation.box([0.1, 4.0, 2.5], trimesh.transformations.translation_matrix(c))
        for c in ([-0.05, 2.0, 1.25], [6.05, 2.0, 1.25])
    ]
    trimesh.util.concatenate(walls).export(folder / "walls.obj")
    (folder / "foreign").mkdir()
    (folder / "foreign" / "val_00.glb").write_bytes(b"someone else's house")
    (folder / "foreign" / "val_00.json").write_text('{"seed": 1}\n')
    free = np.zeros((12, 12), np.uint8)
    free[0, :] = free[-1, :] = free[:, 0] = free[:, -1] = 1
    np.save(folder / "bare.npy", free)
    (folder / "fake.npy").write_text("not numpy\n")
    (folder / "zero.npy").write_bytes(b"")
    np.save(folder / "objects.npy", np.array([{"a": 1}, None], dtype=object), allow_pickle=True)
    np.save(folder / "cube.npy", np.zeros((3, 3, 3)))
    np.save(folder / "empty.npy", np.zeros((0, 0)))
    np.save(folder / "full.npy", np.ones((8, 8)))
    (folder / "garbage.png").write_bytes(b"\x89PNG\r\n\x1a\n" + bytes(30))
    for stem, grid in (
        ("negcell", (-1.0, 12, 12)),
        ("wrongshape", (0.4, 5, 7)),
        ("placed", (0.4, 12, 12)),
    ):
        np.save(folder / f"{stem}.npy", free)
        cell, rows, cols = grid
        sidecar = {
            "grid": {
                "origin_x": 0.0,
                "origin_y": 4.8,
                "cell_size": cell,
                "rows": rows,
                "cols": cols,
            }
        }
        (folder / f"{stem}.json").write_text(json.dumps(sidecar))
    cv2.imwrite(str(folder / "blank.png"), np.full((300, 400, 3), 235, np.uint8))
    (folder / "points.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\n")
    (folder / "earlier").mkdir()  # what an earlier navigate left: never overwritten unasked
    (folder / "earlier" / "episode_000.json").write_text('{"mine": true}\n')
    (folder / "earlier" / "animation_000.gif").write_bytes(b"GIF89a mine")
    from cmn_taichi.maps.io import save_map
    from cmn_taichi.sim.world import load_world

    split = load_world(HOUSE).coarse_map(0.5)
    split.grid[7, 7] = 1  # the one door through row 7 closed: north and south cut apart
    save_map(split, folder / "split")
    (folder / "noimage.yaml").write_text("image: gone.pgm\nresolution: 0.05\norigin: [0, 0, 0]\n")
    (folder / "garbage.yaml").write_text("{{{ not: yaml: at all\n")
    laughs = "a: &a [x, x, x, x, x, x, x, x, x]\n" + "".join(
        f"{b}: &{b} [{', '.join(['*' + a] * 9)}]\n"
        for a, b in zip("abcdefgh", "bcdefghi", strict=True)
    )
    (folder / "laughs.yaml").write_text(laughs + "image: *i\nresolution: 0.05\norigin: [0, 0, 0]\n")
    (folder / "booly.yaml").write_text("image: m.pgm\nresolution: true\norigin: [0, 0, 0]\n")
    (folder / "piped.yaml").write_text("image: pipe.pgm\nresolution: 0.05\norigin: [0, 0, 0]\n")
    (folder / "huge.yaml").write_text("# a comment\n" * 90_000)  # 1.08 MB


def _snapshot(folder: Path) -> dict[str, str]:
    return {
        str(p.relative_to(folder)): (
            "dir"
            if p.is_dir()
            else hashlib.sha256(p.read_bytes()).hexdigest()
            if p.is_file()
            else "special"  # a pipe: reading it would wait for a writer
        )
        for p in sorted(folder.rglob("*"))
    }


def _case_folder(template: Path, folder: Path) -> None:
    """The inputs in ``folder``: the template's files, and the named pipes that no copy takes
    (copying one would wait for a writer)."""
    shutil.copytree(template, folder, dirs_exist_ok=True)
    for pipe in ("pipe.pgm", "pipe.yaml"):
        os.mkfifo(folder / pipe)


def _check(outcome: dict, words: str) -> None:
    lines = [
        line
        for line in outcome["stderr"].splitlines()
        if line.strip() and not line.startswith(("[Taichi]", "warning:"))
    ]
    assert outcome["code"] != 0, outcome["stderr"]
    assert "Traceback" not in outcome["stderr"], outcome["stderr"]
    assert len(lines) == 1 and lines[0].startswith("error: "), outcome["stderr"]
    assert words in lines[0], lines[0]
    assert outcome["unchanged"], "the folder it ran in changed"


@pytest.fixture(scope="module")
def template(tmp_path_factory) -> Path:
    """The inputs, made once and copied into each case's folder."""
    folder = tmp_path_factory.mktemp("bad_input_files")
    _make_files(folder)
    return folder


def test_the_table_is_long_enough():
    assert len(CASES) >= 60 and len({c[0] for c in CASES}) == len(CASES)
    assert set(IN_PROCESSES) <= {c[0] for c in CASES}


# --- in this process


@pytest.fixture()
def taichi_once(monkeypatch, taichi_cpu):
    """``init_taichi`` as ``ensure_taichi`` does it: initialised already (``taichi_cpu``), Taichi
    is not initialised again, which would destroy the fields other tests of this process hold.
    It still checks the arch and warns where another backend runs than the one asked for."""
    from cmn_taichi import runtime

    initialise = runtime.init_taichi

    def init_once(arch: str = "cpu", num_threads: int | None = None, debug: bool = False) -> str:
        from taichi.lang import impl

        if impl.get_runtime().prog is None or arch not in runtime.ARCHS:
            return initialise(arch, num_threads, debug)  # nothing to destroy, or refused
        running = impl.current_cfg().arch.name
        running = "cpu" if running in ("x64", "arm64") else running
        if arch not in (running, "gpu") or (arch == "gpu" and running == "cpu"):
            print(f"warning: Taichi has no {arch} backend here; running on the {running}",
                  file=sys.stderr)  # fmt: skip
        return running

    monkeypatch.setattr(runtime, "init_taichi", init_once)


def _as_python_warns() -> None:
    """Python's default warning filters (as a process without -W starts with), in place of
    pytest's, which catch everything."""
    warnings.simplefilter("default")
    for category in (DeprecationWarning, PendingDeprecationWarning, ImportWarning, ResourceWarning):
        warnings.simplefilter("ignore", category)


def _printed_by_logging(record: logging.LogRecord) -> bool:
    """Whether a process would print ``record`` on stderr: logging's last resort prints records of
    WARNING and above that reach no handler (pytest's own handlers on the root do not count)."""
    if record.levelno < logging.WARNING:
        return False
    logger: logging.Logger | None = logging.getLogger(record.name)
    while logger is not None:
        if any(not type(h).__module__.startswith("_pytest") for h in logger.handlers):
            return False
        logger = logger.parent if logger.propagate else None
    return True


@pytest.mark.parametrize(("case_id", "args", "words"), CASES, ids=[c[0] for c in CASES])
def test_bad_input_gets_one_error_line(
    case_id, args, words, template, tmp_path, monkeypatch, capfd, caplog, taichi_once
):
    _case_folder(template, tmp_path)
    monkeypatch.chdir(tmp_path)
    before = _snapshot(tmp_path)
    caplog.set_level(logging.WARNING)
    capfd.readouterr()
    printed = []
    with warnings.catch_warnings(record=True) as caught:
        _as_python_warns()
        try:
            code = main(list(args))
        except SystemExit as exc:  # as `python -m cmn_taichi` would end
            code = exc.code if isinstance(exc.code, int) else int(exc.code is not None)
        except Exception:  # what a process would print as it died
            code, printed = 1, [traceback.format_exc()]
    stdout, stderr = capfd.readouterr()
    printed += [warnings.formatwarning(w.message, w.category, w.filename, w.lineno) for w in caught]
    printed += [r.getMessage() for r in caplog.records if _printed_by_logging(r)]
    outcome = {
        "code": code,
        "stderr": "\n".join([stderr, *printed]),
        "unchanged": _snapshot(tmp_path) == before,
    }
    _check(outcome, words)


# --- in real processes


def _run(folder: Path, args: list[str]) -> dict:
    before = _snapshot(folder)
    env = dict(os.environ, TI_SKIP_VERSION_CHECK="ON")
    result = subprocess.run(
        [sys.executable, "-m", "cmn_taichi", *args],
        cwd=folder,
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )
    return {
        "code": result.returncode,
        "stdout": result.stdout,
        "stderr": result.stderr,
        "unchanged": _snapshot(folder) == before,
    }


@pytest.fixture(scope="module")
def process_outcomes(template, tmp_path_factory) -> dict[str, dict]:
    """The ``IN_PROCESSES`` cases, each in a copy of the inputs, run a few at a time."""
    root = tmp_path_factory.mktemp("bad_input_processes")
    cases = [case for case in CASES if case[0] in IN_PROCESSES]
    folders = {}
    for case_id, _, _ in cases:
        folders[case_id] = root / hashlib.sha1(case_id.encode()).hexdigest()[:10]
        _case_folder(template, folders[case_id])
    with ThreadPoolExecutor(max_workers=4) as pool:
        futures = {cid: pool.submit(_run, folders[cid], args) for cid, args, _ in cases}
        return {cid: future.result() for cid, future in futures.items()}


@pytest.mark.slow  # 6-7 s: eight processes (all cases run in-process too)
@pytest.mark.parametrize(
    ("case_id", "args", "words"),
    [case for case in CASES if case[0] in IN_PROCESSES],
    ids=[case[0] for case in CASES if case[0] in IN_PROCESSES],
)
def test_bad_input_in_a_real_process(process_outcomes, case_id, args, words):
    outcome = process_outcomes[case_id]
    _check(outcome, words)
    assert outcome["code"] == 2, outcome["stderr"]  # the exit status the README gives
    assert "[Taichi]" not in outcome["stdout"], outcome["stdout"]  # stdout carries results


def _options(parser, command=""):
    import argparse

    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in action.choices.items():
                yield from _options(sub, f"{command} {name}".strip())
        elif action.option_strings and not isinstance(
            action, (argparse._HelpAction, argparse._VersionAction, argparse._StoreTrueAction)
        ):
            yield command, action


def test_every_option_has_help_that_gives_its_default():
    from cmn_taichi.cli import build_parser

    missing = [
        f"{command} {action.option_strings[0]}"
        for command, action in _options(build_parser())
        if action.help != argparse.SUPPRESS  # an old spelling, hidden
        and (not action.help or (not action.required and "default" not in action.help))
    ]
    assert not missing, missing


def test_the_arch_that_ran_is_reported_and_a_fallback_warned(tmp_path):
    env = dict(os.environ, TI_SKIP_VERSION_CHECK="ON")
    result = subprocess.run(
        [sys.executable, "-m", "cmn_taichi", "render", "--pose", "2,2,0", "--arch", "cuda",
         "--size", "16", "--out", str(tmp_path / "r.png"), "--json"],
        env=env, capture_output=True, text=True, timeout=300, check=True,
    )  # fmt: skip
    arch = json.loads(result.stdout)["arch"]
    assert arch in ("cuda", "cpu")
    assert ("warning: Taichi has no cuda backend here" in result.stderr) == (arch == "cpu")
