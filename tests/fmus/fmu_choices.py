"""The number of a named value of an FMU's Integer choice (a host's user interface does this).

A model-selecting parameter (a stage's ``dof``, a fault's ``kind``, a torque ``law``) is an
Integer numbering its values from 1; its description ends with the list
"(1 spur, 2 helical, 3 bevel)" (gearcore.fmi.framework.variables.field_var), and its declared type
in the modelDescription carries the same list.
"""


def choice_value(var, item: str) -> int:
    """The number of value ``item`` of the FMPy model variable ``var``."""
    text = (var.description or "").rsplit("(", 1)[-1].rstrip(")")
    listed = dict(reversed(part.split(" ", 1)) for part in text.split(", ") if " " in part)
    if item not in listed:
        raise KeyError(f"{var.name}: no value {item!r} in {text!r}")
    return int(listed[item])


def with_choices(variables: dict, values: dict) -> dict:
    """``values`` with each named value of an Integer choice replaced by its number
    (``variables``: name -> FMPy model variable)."""
    return {k: choice_value(variables[k], v) if isinstance(v, str) and variables[k].type == "Integer" else v
            for k, v in values.items()}
