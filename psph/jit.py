"""Jitted copies of a template function with given functions in its globals.

A pair loop (psph.sph.pairs) or an EOS dispatch (psph.physics.eos) is written once as a plain
Python template whose calls name hooks (PAIR, STATE, ...) it does not define; specialise() makes a
copy of it with the hooks in its globals and compiles it with Numba, which inlines them as it would
a hand-written function (a function passed as an argument would be an indirect call). The copy is
cached on disk like every other kernel: its code object carries the file that defines the hooks, so
editing them invalidates the cache, and its own name, so each combination has its own cache entry.
"""

import types

from numba import njit


def specialise(template, name: str, module_file: str, hooks: dict, **jit_options):
    """The template compiled with `hooks` as globals; name: unique per combination."""
    namespace = dict(template.__globals__)
    namespace.update(hooks)
    code = template.__code__.replace(co_filename=module_file, co_name=name)
    fn = types.FunctionType(code, namespace, name)
    fn.__qualname__ = name
    fn.__module__ = template.__module__
    return njit(cache=True, **jit_options)(fn)
