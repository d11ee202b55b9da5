#!/usr/bin/env python3
"""OpenSim 4.6's own static optimization of arm26 with Millard2012EquilibriumMuscle.

OpenSim's reference std_Millard2012EquilibriumMuscle_arm26_StaticOptimization_*.sto dates from
2012, when the Millard muscle had other default curves; OpenSim 4.6 no longer reproduces it
(BIClong's activation differs by 0.045, BICshort's force by 8.1 N). This script writes what
OpenSim 4.6 itself computes today, for the osim crate's test to compare with.

How to run (needs the `opensim` wheel from PyPI, OpenSim 4.6):

    python3 -m venv /tmp/osim-venv && /tmp/osim-venv/bin/pip install opensim
    /tmp/osim-venv/bin/python bench/opensim_arm26_millard.py

It copies data/opensim/arm26.osim with its <Thelen2003Muscle> elements renamed to
<Millard2012EquilibriumMuscle> (as OpenSim's testStaticOptimization renames them), runs
OpenSim's AnalyzeTool with data/opensim/arm26_Setup_StaticOptimization.xml in a temporary
folder, and writes data/opensim/opensim46_Millard2012EquilibriumMuscle_arm26_StaticOptimization_
{activation,force}.sto.
"""
import os
import shutil
import tempfile

import opensim as osim

HERE = os.path.dirname(os.path.abspath(__file__))
DATA = os.path.join(os.path.dirname(HERE), "data", "opensim")

with tempfile.TemporaryDirectory() as work:
    text = open(os.path.join(DATA, "arm26.osim")).read()
    text = text.replace("<Thelen2003Muscle ", "<Millard2012EquilibriumMuscle ")
    text = text.replace("</Thelen2003Muscle>", "</Millard2012EquilibriumMuscle>")
    open(os.path.join(work, "arm26.osim"), "w").write(text)
    for f in ("arm26_InverseKinematics.mot", "arm26_Setup_StaticOptimization.xml"):
        shutil.copy(os.path.join(DATA, f), work)
    os.chdir(work)
    tool = osim.AnalyzeTool("arm26_Setup_StaticOptimization.xml")
    tool.setName("millard46")
    tool.setResultsDir("out")
    tool.run()
    for kind in ("activation", "force"):
        shutil.copy(
            os.path.join(work, "out", f"millard46_StaticOptimization_{kind}.sto"),
            os.path.join(DATA, f"opensim46_Millard2012EquilibriumMuscle_arm26_StaticOptimization_{kind}.sto"),
        )
print("OpenSim", osim.GetVersion())
