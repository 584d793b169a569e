"""SK1xx: material rules, as Sionna RT 2.2 interprets bsdfs (see ``context.py``)."""

from __future__ import annotations

import math

from lxml import etree

from scenekit.lint.context import COLOR_NAMES, Context, Material, find_prop, props
from scenekit.lint.fixes import delete_element_edit, legacy_rewrite_fix

NUMERIC = ("float", "integer")
ALLOWED_PROPS: dict[str, frozenset[str]] = {
    "itu-radio-material": frozenset(
        ("type", "thickness", "scattering_coefficient", "xpd_coefficient", *COLOR_NAMES)
    ),
    "radio-material": frozenset(
        (
            "relative_permittivity",
            "conductivity",
            "thickness",
            "scattering_coefficient",
            "xpd_coefficient",
            *COLOR_NAMES,
        )
    ),
    "absorber-radio-material": frozenset(COLOR_NAMES),
}
_DROPPED_BY_LEGACY = (
    "scattering_coefficient",
    "xpd_coefficient",
    "relative_permittivity",
    "conductivity",
)


def check(ctx: Context) -> None:
    """Run every SK1xx rule."""
    table = ctx.settings.itu_table
    names = set(table.names()) if table is not None else set()
    for mat in ctx.materials:
        elem = mat.elem
        if mat.id is None:
            where = "inside a shape" if not mat.top_level else "at the top level"
            ctx.report("SK105", elem, f'<bsdf type="{mat.type}"> {where} has no id; give it one')
            continue
        if not mat.is_itu and mat.name in names:
            ctx.report(
                "SK104",
                elem,
                f'bsdf id "{mat.id}" is an ITU type name but the bsdf is "{mat.type}"; '
                f'Sionna RT refuses it: use id "mat-itu_{mat.name}" or type="itu-radio-material"',
                attr="id",
            )
        if mat.legacy:
            _check_legacy(ctx, mat, names)
        elif mat.type == "itu-radio-material":
            _check_itu(ctx, mat, names)
            _check_props(ctx, mat)
        elif mat.type in ("radio-material", "absorber-radio-material"):
            _check_props(ctx, mat)

    radio: dict[int, bool] = {}  # by material: most shapes share a handful
    for shape in ctx.shapes:
        m = shape.material
        if m is not None:
            ok = radio.get(id(m))
            if ok is None:
                ok = radio[id(m)] = m.is_radio
            if ok:
                continue  # a radio material: nothing to report
        if shape.type == "merge" or shape.type in ("shapegroup",):
            continue
        if shape.material is None and shape.material_elem is None:
            label = shape.label
            ctx.report(
                "SK101",
                shape.elem,
                f'shape {label} has no bsdf; add <ref id="..." name="bsdf"/> to a radio material',
            )
        elif shape.material is None and shape.dangling:
            continue  # SK006, or defined in an included file
        elif shape.material is None and shape.material_elem is not None:
            rid = ctx.value(shape.material_elem, "id")
            target = ctx.ids.get(rid or "", [None])[0]
            kind = f"<{target.tag}>" if target is not None else "an element"
            ctx.report(
                "SK103",
                shape.material_elem,
                f'shape {shape.label} refers to {kind} "{rid}", which is not a bsdf',
                attr="id",
            )
        elif shape.material is not None and not shape.material.is_radio:
            m = shape.material
            assert shape.material_elem is not None
            ctx.report(
                "SK103",
                shape.material_elem,
                f"shape {shape.label} uses "
                + (f'bsdf "{m.id}"' if m.id is not None else "a bsdf without an id")
                + f' of type "{m.type}", which is not a radio '
                f'material; use type="itu-radio-material" (or an id like "mat-itu_concrete")',
                attr="id" if shape.material_elem.tag == "ref" else None,
            )

    used = ctx.referenced
    for mat in ctx.materials if not ctx.has_includes else ():
        if mat.top_level and mat.id is not None and mat.id not in used:
            edit = delete_element_edit(ctx, mat.elem)
            ctx.report(
                "SK116",
                mat.elem,
                f'material "{mat.id}" is not used by any shape',
                attr="id",
                fix=edit,
            )


def _check_itu_type(ctx: Context, mat: Material, names: set[str]) -> bool:
    """SK102 / SK117 for the resolved ITU type; True when the type is usable."""
    itu = mat.itu_type
    if itu is None or ctx.unresolved(itu):
        return False
    table = ctx.settings.itu_table
    where: tuple[etree._Element, str] = (
        (mat.itu_type_elem, "value") if mat.itu_type_elem is not None else (mat.elem, "id")
    )
    if itu not in names:
        guess = table.suggest(itu) if table is not None else None
        source = "" if mat.itu_type_elem is not None else f' (taken from id "{mat.id}")'
        msg = f'unknown ITU material type "{itu}"{source}'
        if guess:
            msg += f'; did you mean "{guess}"?'
        ctx.report("SK102", where[0], msg, attr=where[1])
        return False
    if table is not None and table.get(itu).display_color is None:
        ctx.report(
            "SK117",
            where[0],
            f'ITU type "{itu}" cannot be loaded from XML by Sionna RT 2.2 (no display colour); '
            'use <bsdf type="radio-material"> with the defaults instead',
            attr=where[1],
        )
        return False
    return True


def _check_itu(ctx: Context, mat: Material, names: set[str]) -> None:
    type_elem = mat.itu_type_elem
    if type_elem is None:
        ctx.report(
            "SK106",
            mat.elem,
            f'itu-radio-material "{mat.id}" has no <string name="type" value="..."/>',
        )
        return
    if type_elem.tag != "string":
        ctx.report(
            "SK118",
            type_elem,
            f"the ITU type must be a <string>, not <{type_elem.tag}>",
        )
        return
    _check_itu_type(ctx, mat, names)


def _check_legacy(ctx: Context, mat: Material, names: set[str]) -> None:
    ok = _check_itu_type(ctx, mat, names)
    elem = mat.elem
    thickness_elem = find_prop(elem, "thickness", ("float",))
    thickness_ok = True
    if thickness_elem is not None:
        raw = thickness_elem.get("value", "")
        try:
            value = float(raw)
        except ValueError:
            thickness_ok = False
            ctx.report(
                "SK118",
                thickness_elem,
                f'Sionna RT reads the thickness of "{mat.id}" with float() before Mitsuba '
                f"substitutes parameters, so {raw!r} fails; write the number",
                attr="value",
            )
        else:
            _check_thickness(ctx, thickness_elem, value)
    for p in props(elem):
        name = p.get("name")
        if name in _DROPPED_BY_LEGACY:
            ctx.report(
                "SK115",
                p,
                f'Sionna RT drops {name} from "{mat.id}" because its id starts with '
                f'"{"mat-" if mat.id and mat.id.startswith("mat-") else ""}itu"; rename the bsdf '
                "to keep it",
                attr="name",
            )
    if mat.type != "itu-radio-material":
        fix = legacy_rewrite_fix(ctx, mat) if ok and thickness_ok else None
        ctx.report(
            "SK114",
            elem,
            f'bsdf "{mat.id}" of type "{mat.type}" becomes ITU "{mat.itu_type}" only through its '
            'id; write type="itu-radio-material" explicitly',
            attr="type",
            fix=fix,
        )


def number(ctx: Context, elem: etree._Element) -> float | None:
    """A numeric property's value; SK118 (and None) when it is not a number."""
    raw = ctx.value(elem)
    if raw is None or ctx.unresolved(raw):
        return None
    if elem.tag not in NUMERIC:
        ctx.report(
            "SK118",
            elem,
            f"{elem.get('name')} must be a <float>, not <{elem.tag}>",
        )
        return None
    try:
        value = float(raw)
    except ValueError:
        ctx.report("SK118", elem, f"{elem.get('name')} = {raw!r} is not a number", attr="value")
        return None
    if math.isnan(value):
        ctx.report("SK118", elem, f"{elem.get('name')} is NaN", attr="value")
        return None
    return value


def _check_thickness(ctx: Context, elem: etree._Element, value: float) -> None:
    if value < 0:
        ctx.report("SK108", elem, f"thickness must be >= 0 [m] (got {value:g})", attr="value")
    elif value == 0:
        ctx.report(
            "SK109",
            elem,
            "thickness is 0 [m]: the slab attenuates nothing; give the real thickness",
            attr="value",
        )


def _check_props(ctx: Context, mat: Material) -> None:
    allowed = ALLOWED_PROPS[mat.type]
    values: dict[str, tuple[etree._Element, float]] = {}
    for p in props(mat.elem):
        name = p.get("name") or ""
        if name not in allowed:
            ok = ", ".join(sorted(allowed))
            ctx.report(
                "SK107",
                p,
                f'{mat.type} "{mat.id}" has no property "{name}" (it accepts {ok})',
                attr="name",
            )
            continue
        if name in COLOR_NAMES or name == "type":
            continue
        value = number(ctx, p)
        if value is not None:
            values[name] = (p, value)
    if "thickness" in values:
        _check_thickness(ctx, *values["thickness"])
    if "relative_permittivity" in values:
        p, v = values["relative_permittivity"]
        if v < 1:
            ctx.report("SK110", p, f"relative_permittivity must be >= 1 (got {v:g})", attr="value")
    if "conductivity" in values:
        p, v = values["conductivity"]
        if v < 0:
            ctx.report("SK111", p, f"conductivity must be >= 0 [S/m] (got {v:g})", attr="value")
    for name in ("scattering_coefficient", "xpd_coefficient"):
        if name in values:
            p, v = values[name]
            if not 0 <= v <= 1:
                ctx.report("SK112", p, f"{name} must lie in [0, 1] (got {v:g})", attr="value")
    if "xpd_coefficient" in values and values["xpd_coefficient"][1] != 0:
        s = values.get("scattering_coefficient")
        if (s is None or s[1] == 0) and 0 <= values["xpd_coefficient"][1] <= 1:
            ctx.report(
                "SK113",
                values["xpd_coefficient"][0],
                "xpd_coefficient has no effect while scattering_coefficient is 0",
                attr="name",
            )
