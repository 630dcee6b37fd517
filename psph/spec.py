"""The building blocks of the scene schema: a key (field), a table, a temperature.

Plain data with no imports, so the modules that declare their own scene keys (the EOS laws of
psph.physics.eos) can use them without importing the schema.
"""

REQUIRED = "<required>"
ABSOLUTE_ZERO_C = -273.15


def field(type_, doc, default=REQUIRED, units="", **rules):
    """One key. type_: number|int|bool|str|vec2. rules: gt ge le choices nonzero
    nonempty optional (absent -> None) default_from ("key" sibling or "table.key")
    with optional scale."""
    spec = {"type": type_, "doc": doc, "units": units, **rules}
    if default is not REQUIRED:
        spec["default"] = default
    elif "default_from" not in rules and not rules.get("optional"):
        spec["required"] = True
    return spec


def table(fields, doc, select=None, variants=None, type_="table"):
    """A table (or, with type_="tables", an array of tables). With `select`, the
    value of that key picks a variant: {choice: {key: REQUIRED | default}}; keys
    of the other variants are rejected."""
    spec = {"type": type_, "doc": doc, "fields": fields}
    if select:
        fields[select]["choices"] = tuple(variants)
        spec.update(select=select, variants=variants)
    return spec


def temperature(doc, default=REQUIRED, **rules):
    return field("number", doc, default, "degC", ge=ABSOLUTE_ZERO_C, **rules)
