"""The optional compiled kernel (everything else is declared in pyproject.toml).

`_mkmquad_fk` is forward kinematics in C (mkmquad_cli/core/fk_kernel.c, buffer protocol only, no
numpy headers). It is optional: without a C compiler the install goes on and the numpy path runs.
"""

from setuptools import Extension, setup

setup(
    ext_modules=[
        Extension("_mkmquad_fk", ["mkmquad_cli/core/fk_kernel.c"], optional=True,
                  extra_compile_args=["-O3"]),
    ]
)
