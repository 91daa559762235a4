"""heap_reuse: after ``reuse_freed_memory`` a block freed and allocated again is not faulted in
again (counted by the process's minor page faults), as it is with glibc's defaults."""

from __future__ import annotations

import platform
import subprocess
import sys

import pytest

CHURN = """
import resource, sys
import numpy as np
from ompl_mamp.single.heap_reuse import reuse_freed_memory

def faults_of_churn():
    f0 = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
    for _ in range(20):
        a = np.ones(2_000_000)  # 16 MB, freed again at once
        del a
    return resource.getrusage(resource.RUSAGE_SELF).ru_minflt - f0

before = faults_of_churn()
assert reuse_freed_memory()
faults_of_churn()  # the first block after the change may still come fresh
print(before, faults_of_churn())
"""


@pytest.mark.skipif(platform.system() != "Linux" or platform.libc_ver()[0] != "glibc", reason="glibc's malloc only")
def test_freed_blocks_are_reused_without_new_page_faults():
    out = subprocess.run([sys.executable, "-c", CHURN], capture_output=True, text=True, check=True).stdout
    before, after = map(int, out.split())
    assert before >= 100  # glibc's default: each 16 MB block comes back from the kernel
    assert after <= before // 10
