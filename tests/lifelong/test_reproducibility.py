"""The same seeds give the same bits on every x86-64 CPU.

One machine is made to compute as another would: OpenBLAS's oldest kernels (``OPENBLAS_CORETYPE``), numpy
without its AVX2 builds (``NPY_DISABLE_CPU_FEATURES``), the C library's SSE2 builds of exp, sin, ... instead of
its FMA ones (``GLIBC_TUNABLES``), MKL's SSE4.2 path, and, in the slow lane, numba compiling for a generic
x86-64. Each changed the skills before the learner's products became fixed-order kernels and the simulator's
functions fdlibm's (docs/reproducibility.md). The golden values are what this code computes; a change that
moves them on purpose (another algorithm, not another CPU) updates them and says so in its note.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

GOLDEN_RUN = Path(__file__).parents[2] / "studies" / "golden_run.py"

GOLDEN = {
    "p1": "2351cca2375894fa207d92a8f359c22717b90c71eccef5e6e671f8d9c564546b",
    "C1": "9e9c7633cb5a816b86957ba90205d096f84a39f2f283617f7961a92048edf3ef",
    "C1 fine-tuned": "89ff4bf7d185165b8fecc8fa3fc9c284fea5164e2241aa2ca8c0e57d8bbe011c",
    "C1 arbitration": "d1fd61b84f5fa86cca401b632e94f6667321ba438c1995873a7868b6d13014ee",
    "b1": "fcb7d5b6ad96235dc532faeaf1f0d91cfcbc8b4477a5cf0517f42ca5c41cae16",
    "b1 seed 1": "42c7c11c812e60ba5dea1a22b491bd42a3b2ddd886a31746f2a5c5107a6c331b",
    "b3 seed 1": "89507d302082ec3c87ccd3c96d3096a11e2d6e0324cdd8efa30c3461a42efdcb",
    "B1 1": "f09b1e5a67df256424e0027ab9d40ef615c950ce345273493e1ad68bba8a2bbd",
    "B1 task-arithmetic": "97fc23319479ecf444571a0d21e39c0864e299abdbb74dd7fd6cb7f5f22b1b1c",
    "B1 ensemble": "8362a6f93afa018439ef2882bcbe474ccfa4b845da7142012effdca594659ae3",
    "B1 product-of-experts": "ad304c95f62ffa5fa59cba2cde408399d3a02511e6f5611e9a811202b5a62931",
    "B1 1 fine-tuned": "c7b87f272da9c01a0bc520bd20226e25cc430af03730cf2f7470d75f213f98c0",
    "C1 evaluation": "[-106.27907387740315, 20.59943247077358]",
    "B1 evaluation, mean": "[6.174442005574605, 6.9994343105078425]",
    "B1 evaluation, drawn": "[11.51811641105672, 6.5947477270658865]",
    "B1 solve": ("[('reuse', None, 0), ('compose', '1', 0), ('constituent', None, 0), ('constituent', None, 0), ('fine"
                 "-tune', None, 2048), ('scratch', None, 2048), ('scratch', None, 2048), ('scratch', None, 2048)]"),
}
"""Actor sha256 of a short p1 run, C1 composed by method 1, fine-tuned and composed by arbitration, a short
Burger b1 run, the Burger's b1 and b3, B1 composed by every operator that takes them and fine-tuned, the
per-trial rewards of one evaluation of C1 and of B1 (by the mean, and drawing), and one solve of B1's path
(``python studies/golden_run.py``)."""

ANOTHER_CPU = {
    "OPENBLAS_CORETYPE": "Prescott",
    "NPY_DISABLE_CPU_FEATURES": "X86_V3",
    "GLIBC_TUNABLES": "glibc.cpu.hwcaps=-AVX2,-FMA,-AVX",
    "MKL_ENABLE_INSTRUCTIONS": "SSE4_2",
    "MKL_CBWR": "AUTO",  # MKL's own choice of code path for this CPU: nothing of ours may depend on it
}


def _golden_run(tmp_path: Path, **settings: str) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k not in ("ATEN_CPU_CAPABILITY", "MKL_CBWR")} | settings
    out = subprocess.run([sys.executable, str(GOLDEN_RUN), str(tmp_path / "golden.db")], env=env,
                         capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr[-3000:]
    return json.loads(out.stdout)


def test_a_short_run_composition_fine_tuning_and_evaluation_give_the_golden_bits(tmp_path):
    assert _golden_run(tmp_path) == GOLDEN


def test_the_same_bits_come_out_of_another_cpus_kernels(tmp_path):
    assert _golden_run(tmp_path, **ANOTHER_CPU) == GOLDEN


@pytest.mark.slow
@pytest.mark.skipif(not os.environ.get("LIFELONG_GENERIC_CPU_TEST"), reason="a minute of compiling every kernel: "
                    "set LIFELONG_GENERIC_CPU_TEST=1 to run it (CI's 20 minutes leave no room for it)")
def test_the_same_bits_come_out_of_numba_compiling_for_a_generic_cpu(tmp_path):
    """Numba's kernels compiled for plain x86-64 (SSE2: vectors a quarter as wide), from an empty cache."""
    assert _golden_run(tmp_path, **ANOTHER_CPU, NUMBA_CPU_NAME="generic",
                       NUMBA_CACHE_DIR=str(tmp_path / "numba-cache")) == GOLDEN
