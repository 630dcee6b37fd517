"""The building blocks of the scene schema: a key (field), a table, a temperature.

Plain data with no imports, so the modules that declare their own scene keys (the EOS laws of
psph.physics.eos) can use them without importing the schema.
"""

REQUIRED = "<required>"
ABSOLUTE_ZERO_C = -273.15


def field(type_, doc, default=REQUIRED, units="", **rules):
    """One key. type_: number|int|bool|str|vec2|schedule. rules: gt ge le choices nonzero
    nonempty optional (absent -> None) default_from ("key" sibling or "table.key")
    with optional scale."""
    spec = {"type": type_, "doc": doc, "units": units, **rules}
    if default is not REQUIRED:
        spec["default"] = default
    elif "default_from" not in rules and not rules.get("optional"):
        spec["required"] = True
    return spec


def table(fields, doc, select=None, variants=None, type_="table", also=()):
    """A table (or, with type_="tables", an array of tables). With `select`, the
    value of that key picks a variant: {choice: {key: REQUIRED | default}}; keys
    of the other variants are rejected. `also`: more (select, variants) pairs that pick
    independently (a body's shape and its boundary type)."""
    spec = {"type": type_, "doc": doc, "fields": fields}
    if select:
        spec.update(select=select, variants=variants)
    for key, choices in ((select, variants),) + tuple(also) if select else ():
        fields[key]["choices"] = tuple(choices)
    if also:
        spec["also"] = tuple(also)
    return spec


def selectors(spec) -> tuple:
    """The (select key, variants) pairs of a table spec, the primary one first."""
    if "select" not in spec:
        return ()
    return ((spec["select"], spec["variants"]),) + tuple(spec.get("also", ()))


def temperature(doc, default=REQUIRED, type_="number", **rules):
    """A temperature in degC (type_ "schedule": a number, a table [[t, T], ...] or a sinusoid)."""
    return field(type_, doc, default, "degC", ge=ABSOLUTE_ZERO_C, **rules)
