"""Every lint rule: stable code, kebab name, default severity, and its documentation.

Codes are never reused. Families: ``SK0`` XML and structure, ``SK1`` materials, ``SK2``
frequency, ``SK3`` naming convention, ``SK4`` meshes and shapes, ``SK9`` suppressions.
``sionna`` records what Sionna RT 2.2 does with a scene that breaks the rule:
``rejects`` (``load_scene`` raises), ``crashes`` (undefined: garbage or a segfault),
``loads`` (it loads; the rule is about physics, safety or hygiene) or ``n/a``. The cross-check test holds the registry to that claim.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from typing import Literal

from scenekit.lint.severity import Severity

FAMILIES: dict[str, str] = {
    "SK0": "XML and structure",
    "SK1": "materials",
    "SK2": "frequency",
    "SK3": "naming convention",
    "SK4": "meshes and shapes",
    "SK9": "suppression comments",
}

DOCS_URL = "https://github.com/scenekit/scenekit/blob/main/docs/lint.md"


@dataclass(frozen=True)
class Rule:
    """A lint rule's identity and documentation."""

    code: str
    name: str
    severity: Severity
    summary: str
    why: str
    bad: str
    good: str
    sionna: Literal["rejects", "crashes", "loads", "n/a"]
    fix: Literal["none", "safe", "unsafe"] = "none"

    @property
    def family(self) -> str:
        """The three-character family prefix, e.g. ``SK1``."""
        return self.code[:3]

    @property
    def anchor(self) -> str:
        """Markdown heading anchor of this rule in docs/lint.md."""
        return f"{self.code.lower()}-{self.name}"

    @property
    def url(self) -> str:
        """Documentation URL (helpUri in SARIF)."""
        return f"{DOCS_URL}#{self.anchor}"

    def explain(self) -> str:
        """The text ``scenekit lint --explain CODE`` prints (Markdown)."""
        sionna = {
            "rejects": "Sionna RT 2.2 refuses to load such a scene.",
            "crashes": "Sionna RT 2.2 may load such a scene with garbage or crash the process "
            "(segmentation fault).",
            "loads": "Sionna RT 2.2 loads such a scene; this rule is about physics, safety or hygiene.",
            "n/a": "This rule is about scenekit itself, not about Sionna RT.",
        }[self.sionna]
        fix = {
            "safe": "`--fix` repairs it safely (the result is what Sionna RT would compute anyway).",
            "unsafe": "`--fix --unsafe-fixes` offers an unsafe fix (it changes what Sionna RT "
            "computes, so plain `--fix` never applies it).",
            "none": "No automatic fix: the right value is a modelling decision.",
        }[self.fix]
        return (
            f"## {self.code} {self.name}\n\n"
            f"{self.summary}\n\n"
            f"Default severity: **{self.severity.value}**. {sionna} {fix}\n\n"
            f"**Why:** {self.why}\n\n"
            f"Bad:\n\n```xml\n{self.bad.strip()}\n```\n\n"
            f"Good:\n\n```xml\n{self.good.strip()}\n```\n"
        )


E, W, N = Severity.ERROR, Severity.WARNING, Severity.NOTE

_ITU = '<bsdf type="itu-radio-material" id="concrete">\n  <string name="type" value="concrete"/>\n</bsdf>'
_SHAPE = (
    '<shape type="ply" id="mesh-wall">\n'
    '  <string name="filename" value="meshes/wall.ply"/>\n'
    '  <ref id="concrete" name="bsdf"/>\n</shape>'
)

_RULES: list[Rule] = [
    # ---------------------------------------------------------------- SK0 XML/structure
    Rule(
        "SK001",
        "xml-syntax-error",
        E,
        "The file is not well-formed XML (or is nested deeper, or is larger, than a scene can be).",
        "Sionna RT parses the scene with Python's ElementTree before Mitsuba sees it; a syntax "
        "error stops the load. Binary garbage and truncated files land here too.",
        '<scene version="2.1.0">\n  <shape type="ply" id="mesh-wall">\n</scene>',
        '<scene version="2.1.0">\n  <shape type="ply" id="mesh-wall">...</shape>\n</scene>',
        "rejects",
    ),
    Rule(
        "SK002",
        "doctype-or-entity",
        E,
        "The file declares a DOCTYPE or uses entity references.",
        "Mitsuba scenes never need a DTD. Entities are how billion-laughs and external-entity "
        "(XXE) attacks work, and scenekit refuses to expand them, so the values they stand "
        "for would be wrong. Sionna itself would expand internal entities and load the file.",
        '<!DOCTYPE scene [<!ENTITY t "0.2">]>\n<scene version="2.1.0">\n'
        '  <float name="thickness" value="&t;"/>\n</scene>',
        '<scene version="2.1.0">\n  <float name="thickness" value="0.2"/>\n</scene>',
        "loads",
    ),
    Rule(
        "SK003",
        "not-utf8",
        E,
        "The file is not UTF-8 text.",
        "Sionna RT opens the scene as text in the platform encoding (UTF-8 on Linux and in CI) "
        "and fails with UnicodeDecodeError on Latin-1, UTF-16 or binary files, whatever the XML "
        "declaration says.",
        '<?xml version="1.0" encoding="ISO-8859-1"?>  <!-- with a byte such as 0xE9 -->',
        '<?xml version="1.0" encoding="utf-8"?>  <!-- saved as UTF-8 -->',
        "rejects",
    ),
    Rule(
        "SK004",
        "missing-scene-version",
        E,
        "The <scene> root has no version attribute, or one that is not MAJOR.MINOR.PATCH.",
        "Mitsuba 3 refuses a scene without a version ('Missing version attribute') and one "
        "written like '2.1' ('Invalid version number').",
        "<scene>\n  ...\n</scene>",
        '<scene version="2.1.0">\n  ...\n</scene>',
        "rejects",
    ),
    Rule(
        "SK005",
        "duplicate-id",
        E,
        "Two elements share one id.",
        "Mitsuba keeps one namespace for all ids (materials and shapes alike) and refuses "
        "duplicates ('duplicate ID').",
        _ITU + "\n" + _ITU,
        _ITU,
        "rejects",
    ),
    Rule(
        "SK006",
        "dangling-ref",
        E,
        'A <ref id="..."> names an id that no element in the file defines.',
        "Mitsuba fails with 'unresolved reference'. Usually a typo or a material that was "
        "renamed or deleted.",
        '<shape type="ply" id="mesh-wall">\n  <ref id="concret" name="bsdf"/>\n</shape>',
        '<shape type="ply" id="mesh-wall">\n  <ref id="concrete" name="bsdf"/>\n</shape>',
        "rejects",
    ),
    Rule(
        "SK007",
        "unresolved-parameter",
        E,
        'An attribute uses $name but no <default name="name" .../> defines it.',
        "Sionna's load_scene passes no parameters to Mitsuba, so every $name needs a "
        "<default>; Mitsuba fails with 'undefined parameter'.",
        '<float name="thickness" value="$t"/>',
        '<default name="t" value="0.2"/>\n...\n<float name="thickness" value="$t"/>',
        "rejects",
    ),
    Rule(
        "SK008",
        "name-collision",
        E,
        "An object (shape id without 'mesh-') has the same name as a material.",
        "Sionna RT keeps one namespace for objects, materials and devices, and fails with "
        "'Name ... is already used'. With merge_shapes=False (needed to keep per-object "
        "names) it always fails; with the default merging it fails whenever the object keeps "
        "its own name (it is the only shape with its material), and loads only by luck.",
        '<bsdf type="itu-radio-material" id="wall">...</bsdf>\n<shape type="ply" id="mesh-wall">...</shape>',
        '<bsdf type="itu-radio-material" id="concrete">...</bsdf>\n<shape type="ply" id="mesh-wall">...</shape>',
        "rejects",
    ),
    Rule(
        "SK009",
        "unresolved-include",
        E,
        'An <include filename="..."/> names a file that does not exist, lies outside the '
        "scene folder, cannot be parsed or includes itself; or a <path> folder is missing.",
        "Mitsuba fails with 'included file not found' (or '<path>: folder not found'). A scene "
        "is linted as Mitsuba assembles it: each include resolved against the including file's "
        "folder, then the scene's, and its findings reported in the fragment at their own line; "
        "an unresolved include leaves ids unknown, so dangling-ref and unused-material stay "
        "quiet for that scene.",
        '<include filename="parts/missing.xml"/>',
        '<include filename="parts/street.xml"/>  <!-- the file exists -->',
        "rejects",
    ),
    Rule(
        "SK010",
        "unknown-element",
        E,
        "An element Mitsuba 3 does not know (<srgb>, <blackbody>, <xi:include>, a typo).",
        "Mitsuba refuses the whole scene: 'encountered an unsupported XML element'. Sionna "
        "passes the XML through unchanged, so it refuses it too. An <xi:include> in particular "
        "is never expanded by Mitsuba, lint or convert: nothing it points to is read.",
        '<bsdf type="diffuse" id="paint">\n  <srgb name="reflectance" value="0.5"/>\n</bsdf>',
        '<bsdf type="diffuse" id="paint">\n  <rgb name="reflectance" value="0.5"/>\n</bsdf>',
        "rejects",
    ),
    Rule(
        "SK011",
        "unexpected-attribute",
        E,
        "An attribute Mitsuba does not accept on that element (or a namespace declaration).",
        "Mitsuba checks every element's attributes and refuses the scene: 'unexpected "
        "attribute ... in element ...'. Objects take type, id and name; properties name and "
        "value; transform steps their coordinates.",
        '<float name="thickness" value="0.2" unit="m"/>',
        '<float name="thickness" value="0.2"/>',
        "rejects",
    ),
    # ---------------------------------------------------------------- SK1 materials
    Rule(
        "SK101",
        "shape-without-material",
        E,
        "A shape has no bsdf at all (no <ref> and no nested <bsdf>).",
        "Mitsuba gives such a shape a default diffuse bsdf, and Sionna RT then refuses it: "
        "'Found shape ... with associated material \"\", which is not a radio material'.",
        '<shape type="ply" id="mesh-wall">\n  <string name="filename" value="meshes/wall.ply"/>\n</shape>',
        _SHAPE,
        "rejects",
    ),
    Rule(
        "SK102",
        "unknown-itu-material",
        E,
        "An ITU material names a type that is not in the ITU-R P.2040 table (with a did-you-mean).",
        "Sionna RT knows exactly the table's types (concrete, brick, plasterboard, wood, glass, "
        "...); anything else fails with 'Invalid ITU material type'. This covers both "
        '<string name="type"> and the type taken from a legacy id such as mat-itu_concret.',
        '<bsdf type="itu-radio-material" id="wall">\n  <string name="type" value="concret"/>\n</bsdf>',
        '<bsdf type="itu-radio-material" id="wall">\n  <string name="type" value="concrete"/>\n</bsdf>',
        "rejects",
    ),
    Rule(
        "SK103",
        "non-radio-material",
        E,
        "A shape uses a bsdf that is not a radio material and has no ITU naming.",
        "Only itu-radio-material, radio-material and absorber-radio-material (or a bsdf whose id "
        "starts with mat-itu_ / itu_ / itu-, which Sionna rewrites) can sit on a shape; a visual "
        "bsdf such as diffuse or principled is refused at load time.",
        '<bsdf type="diffuse" id="mat-Wall"/>\n<shape type="ply" id="mesh-wall">\n  <ref id="mat-Wall"/>\n</shape>',
        '<bsdf type="itu-radio-material" id="mat-Wall">\n  <string name="type" value="concrete"/>\n</bsdf>',
        "rejects",
    ),
    Rule(
        "SK104",
        "bare-itu-name",
        E,
        "A bsdf that is not an itu-radio-material has an id equal to an ITU type name.",
        "Sionna RT refuses it: 'ITU material names must start with \"itu_\"'. It guards against "
        "a material that looks like ITU concrete but is not.",
        '<bsdf type="diffuse" id="concrete"/>',
        '<bsdf type="diffuse" id="mat-itu_concrete"/>  <!-- or an explicit itu-radio-material -->',
        "rejects",
    ),
    Rule(
        "SK105",
        "bsdf-missing-id",
        E,
        "A top-level bsdf, or one nested directly in a shape, has no id.",
        "Sionna RT names materials after their id and refuses a bsdf without one "
        "('found BSDF element without name or id attribute').",
        '<shape type="ply" id="mesh-wall">\n  <bsdf type="itu-radio-material">...</bsdf>\n</shape>',
        '<shape type="ply" id="mesh-wall">\n  <bsdf type="itu-radio-material" id="concrete">...</bsdf>\n</shape>',
        "rejects",
    ),
    Rule(
        "SK106",
        "itu-missing-type",
        E,
        'An itu-radio-material has no <string name="type">.',
        "Sionna RT needs the ITU type to look up permittivity and conductivity: 'Missing "
        'property "type"\'.',
        '<bsdf type="itu-radio-material" id="wall">\n  <float name="thickness" value="0.2"/>\n</bsdf>',
        '<bsdf type="itu-radio-material" id="wall">\n  <string name="type" value="concrete"/>\n'
        '  <float name="thickness" value="0.2"/>\n</bsdf>',
        "rejects",
    ),
    Rule(
        "SK107",
        "unknown-material-property",
        E,
        "A radio material has a property Sionna RT does not know.",
        "radio-material and itu-radio-material hand unknown properties to the Lambertian "
        "scattering pattern, which fails ('LambertianPattern() takes no arguments'); "
        "absorber-radio-material takes only a colour and Mitsuba rejects unused properties. "
        "Usually a typo such as permitivity.",
        '<bsdf type="radio-material" id="glass">\n  <float name="permitivity" value="6.3"/>\n</bsdf>',
        '<bsdf type="radio-material" id="glass">\n  <float name="relative_permittivity" value="6.3"/>\n</bsdf>',
        "rejects",
    ),
    Rule(
        "SK108",
        "negative-thickness",
        E,
        "A material thickness is negative.",
        "Thickness [m] is the slab thickness used for transmission; Sionna RT refuses d < 0. "
        "This is never auto-fixed: only you know the wall.",
        '<float name="thickness" value="-0.2"/>',
        '<float name="thickness" value="0.2"/>',
        "rejects",
    ),
    Rule(
        "SK109",
        "zero-thickness",
        W,
        "A material thickness is zero.",
        "Sionna RT accepts d = 0, but a zero-thickness slab lets rays through with no "
        "attenuation, which is almost never what a wall, floor or window does.",
        '<float name="thickness" value="0"/>',
        '<float name="thickness" value="0.01"/>  <!-- e.g. a 1 cm glass pane -->',
        "loads",
    ),
    Rule(
        "SK110",
        "permittivity-below-one",
        E,
        "A radio-material's relative_permittivity is below 1.",
        "The real relative permittivity of a passive material is at least 1 (vacuum); Sionna RT "
        "refuses smaller values.",
        '<float name="relative_permittivity" value="0.5"/>',
        '<float name="relative_permittivity" value="4.5"/>',
        "rejects",
    ),
    Rule(
        "SK111",
        "negative-conductivity",
        E,
        "A radio-material's conductivity [S/m] is negative.",
        "A negative conductivity would create energy; Sionna RT refuses it.",
        '<float name="conductivity" value="-0.01"/>',
        '<float name="conductivity" value="0.01"/>',
        "rejects",
    ),
    Rule(
        "SK112",
        "coefficient-out-of-range",
        E,
        "A scattering_coefficient or xpd_coefficient lies outside [0, 1].",
        "Both are fractions of energy (S and K_x in Sionna's docs); Sionna RT refuses values "
        "outside [0, 1].",
        '<float name="scattering_coefficient" value="1.5"/>',
        '<float name="scattering_coefficient" value="0.3"/>',
        "rejects",
    ),
    Rule(
        "SK113",
        "xpd-without-scattering",
        N,
        "An xpd_coefficient is set but the scattering_coefficient is 0.",
        "K_x only affects diffusely scattered energy; with S = 0 it has no effect, which "
        "usually means the scattering coefficient was forgotten.",
        '<float name="xpd_coefficient" value="0.2"/>',
        '<float name="scattering_coefficient" value="0.3"/>\n<float name="xpd_coefficient" value="0.2"/>',
        "loads",
    ),
    Rule(
        "SK114",
        "legacy-itu-naming",
        N,
        "A visual bsdf (diffuse, principled, twosided...) is turned into an ITU material only "
        "by its mat-itu_* / itu_* id.",
        "Sionna RT rewrites such a bsdf at load time, keeping only type, thickness and colour. "
        "An explicit itu-radio-material says the same thing visibly. The fix writes exactly "
        "what Sionna would build (same id, type, thickness and colour), so nothing changes.",
        '<bsdf type="diffuse" id="mat-itu_brick">\n  <rgb name="reflectance" value="0.6 0.2 0.1"/>\n</bsdf>',
        '<bsdf type="itu-radio-material" id="mat-itu_brick">\n  <string name="type" value="brick"/>\n'
        '  <float name="thickness" value="0.1"/>\n  <rgb name="color" value="0.6 0.2 0.1"/>\n</bsdf>',
        "loads",
        "safe",
    ),
    Rule(
        "SK115",
        "property-dropped-by-itu-id",
        W,
        "A bsdf whose id starts with mat-itu_ / itu_ / itu- sets a property Sionna RT drops.",
        "For such ids Sionna RT rebuilds the bsdf from type, thickness and colour only, so a "
        "scattering_coefficient or xpd_coefficient is silently lost (no diffuse scattering). "
        'Rename the bsdf (e.g. id="brick") to keep them.',
        '<bsdf type="itu-radio-material" id="mat-itu_brick">\n  <string name="type" value="brick"/>\n'
        '  <float name="scattering_coefficient" value="0.4"/>\n</bsdf>',
        '<bsdf type="itu-radio-material" id="brick-rough">\n  <string name="type" value="brick"/>\n'
        '  <float name="scattering_coefficient" value="0.4"/>\n</bsdf>',
        "loads",
    ),
    Rule(
        "SK116",
        "unused-material",
        W,
        "A top-level bsdf is not referenced by any shape or other element.",
        "Unused materials are dead weight and often a sign that a shape points at the wrong "
        "one. Removing it cannot change the simulation (Sionna RT only registers materials "
        "that objects use), so --fix deletes it.",
        _ITU
        + '\n<bsdf type="itu-radio-material" id="old-glass">...</bsdf>  <!-- no shape uses it -->',
        _ITU,
        "loads",
        "safe",
    ),
    Rule(
        "SK117",
        "vacuum-from-xml",
        E,
        "An ITU material of type vacuum is declared in XML.",
        "Sionna RT 2.2 has no display colour for vacuum and fails with KeyError: 'vacuum' "
        'whenever it builds one from XML, even with a <rgb name="color">. A radio-material '
        "with the defaults (relative_permittivity 1, conductivity 0) is the same medium.",
        '<bsdf type="itu-radio-material" id="air">\n  <string name="type" value="vacuum"/>\n</bsdf>',
        '<bsdf type="radio-material" id="air">\n  <float name="relative_permittivity" value="1"/>\n'
        '  <float name="conductivity" value="0"/>\n</bsdf>',
        "rejects",
    ),
    Rule(
        "SK118",
        "property-wrong-type",
        E,
        "A material property has the wrong XML type or an unparsable value.",
        "Numbers must be <float> (or <integer>) with a numeric value and the ITU type a "
        "<string>; Sionna RT fails comparing a string with a number.",
        '<string name="thickness" value="0.2"/>',
        '<float name="thickness" value="0.2"/>',
        "rejects",
    ),
    # ---------------------------------------------------------------- SK2 frequency
    Rule(
        "SK201",
        "undefined-at-load-frequency",
        E,
        "An ITU material is not defined at 3.5 GHz, where Sionna RT evaluates every material "
        "while loading.",
        "load_scene sets the default 3.5 GHz before you can choose a frequency, so a scene "
        "using clear_acrylic or floorboard (defined only above 50 GHz) cannot be loaded at all.",
        '<string name="type" value="floorboard"/>',
        '<bsdf type="radio-material" id="floorboard">  <!-- your own fit, valid at 3.5 GHz too -->\n'
        '  <float name="relative_permittivity" value="3.66"/>\n</bsdf>',
        "rejects",
    ),
    Rule(
        "SK202",
        "undefined-at-frequency",
        E,
        "An ITU material is not defined at the configured frequency, or somewhere in the "
        "configured band (frequency-hz / band-hz, --frequency / --band).",
        "Sionna RT raises 'Properties of ITU material ... are not defined for this frequency' "
        "when scene.frequency is set outside every band of a material (for example brick above "
        "40 GHz). It compares in float32, so an exact band edge such as marble at 60 GHz fails "
        "too; the message says so.",
        '<string name="type" value="brick"/>  <!-- linted with --frequency 60e9 -->',
        '<string name="type" value="concrete"/>  <!-- defined 1-100 GHz -->',
        "rejects",
    ),
    # ---------------------------------------------------------------- SK3 naming
    Rule(
        "SK301",
        "name-material-mismatch",
        W,
        "An object's name says one thing and its ITU material another (e.g. window_3 in concrete).",
        "scenekit's naming rules map names (in several languages) to a category and the ITU "
        "materials acceptable for it; a window modelled as concrete blocks the signal a real "
        "window lets through. Custom rules come from naming-rules / --rules.",
        '<shape type="ply" id="mesh-window_3">\n  <ref id="concrete"/>\n</shape>',
        '<shape type="ply" id="mesh-window_3">\n  <ref id="glass"/>\n</shape>',
        "loads",
    ),
    # ---------------------------------------------------------------- SK4 meshes
    Rule(
        "SK401",
        "mesh-file-missing",
        E,
        "A ply/obj/serialized shape has no filename, or its file does not exist.",
        "Sionna RT resolves mesh paths against the scene file's folder; a missing file fails "
        "the load ('file not found').",
        '<string name="filename" value="meshes/wal.ply"/>',
        '<string name="filename" value="meshes/wall.ply"/>',
        "rejects",
    ),
    Rule(
        "SK402",
        "mesh-path-escapes",
        E,
        "A mesh path is absolute or climbs out of the scene folder with '..'.",
        "A scene must be a self-contained folder that works on any machine and in CI; and a "
        "scene from elsewhere must not make tools read arbitrary files. Sionna itself would "
        "follow the path.",
        '<string name="filename" value="../../other_project/meshes/wall.ply"/>',
        '<string name="filename" value="meshes/wall.ply"/>',
        "loads",
    ),
    Rule(
        "SK403",
        "analytic-shape",
        E,
        "A shape is an analytic primitive (sphere, disk, cylinder, curves, sdf, instance...).",
        "Sionna RT traces triangle meshes only ('Only triangle meshes are supported'). cube and "
        "rectangle are built as meshes and work.",
        '<shape type="sphere" id="pillar">...</shape>',
        '<shape type="ply" id="mesh-pillar">\n  <string name="filename" value="meshes/pillar.ply"/>\n</shape>',
        "rejects",
    ),
    Rule(
        "SK404",
        "unknown-shape-type",
        E,
        "A shape's type is not a Mitsuba shape plugin.",
        "Mitsuba fails with 'Plugin ... not found'. Supported: ply, obj, serialized, cube, "
        "rectangle.",
        '<shape type="stl" id="mesh-wall">...</shape>',
        '<shape type="ply" id="mesh-wall">...</shape>',
        "rejects",
    ),
    Rule(
        "SK405",
        "unreadable-mesh",
        E,
        "A mesh file cannot be read: not a PLY, a broken header, a truncated body, or an "
        "unsupported suffix.",
        "Mitsuba's loaders fail on such files, and the load stops.",
        '<string name="filename" value="meshes/wall.stl"/>',
        '<string name="filename" value="meshes/wall.ply"/>',
        "rejects",
    ),
    Rule(
        "SK406",
        "empty-mesh",
        E,
        "A mesh has no vertices or no faces.",
        "Mitsuba's mesh loader fails on empty meshes (e.g. 'Storing new normals in a Mesh "
        "that didn't have normals'), which is what an exporter writes for an empty object.",
        "meshes/wall.ply: element vertex 0 / element face 0",
        "meshes/wall.ply: element vertex 4 / element face 2",
        "rejects",
    ),
    Rule(
        "SK407",
        "non-triangle-mesh",
        E,
        "A mesh has faces that are not triangles (quads, n-gons).",
        "Mitsuba's PLY loader reads triangles only ('incompatible contents -- is this a "
        "triangle mesh?!'). Triangulate on export.",
        "meshes/wall.ply: 4 vertex_indices per face",
        "meshes/wall.ply: 3 vertex_indices per face",
        "rejects",
    ),
    Rule(
        "SK408",
        "nan-vertices",
        E,
        "A mesh has NaN or infinite vertex coordinates.",
        "Mitsuba refuses them ('mesh contains invalid vertex position data').",
        "meshes/wall.ply: vertex 17 = (nan, 0, 3)",
        "meshes/wall.ply: all vertices finite",
        "rejects",
    ),
    Rule(
        "SK409",
        "degenerate-triangles",
        W,
        "A mesh has zero-area triangles (repeated or collinear vertices).",
        "They load, but carry no surface and no normal; rays that hit them give undefined "
        "reflections. Usually left over from simplification or export.",
        "meshes/wall.ply: face 5 = (3, 3, 8)",
        "meshes/wall.ply: every face spans a non-zero area",
        "loads",
    ),
    Rule(
        "SK410",
        "face-index-out-of-range",
        E,
        "A mesh face refers to a vertex that does not exist.",
        "Mitsuba does not check the indices: Sionna RT then reads past the vertex array while "
        "building the mesh edges, and either loads garbage geometry or crashes the whole "
        "process with a segmentation fault. The file is corrupt; re-export it.",
        "meshes/wall.ply: 4 vertices, face 0 = (0, 1, 9)",
        "meshes/wall.ply: 4 vertices, face 0 = (0, 1, 2)",
        "crashes",
    ),
    Rule(
        "SK411",
        "wall-crossed-twice",
        W,
        "Two parallel, opposite-facing faces (of one closed solid, or two sheets) lie one "
        "material thickness apart, so a ray through the wall counts the thickness twice.",
        "Sionna RT applies a material's thickness as a slab at every surface a ray crosses "
        "(the ITU-R P.2040 single-layer slab: two air/material interfaces and the attenuation "
        "over d, each time). A wall modelled as a closed solid, its faces d apart, with "
        "thickness = d is crossed twice and attenuates like a 2d wall: for 0.2 m of concrete "
        "at 3.5 GHz, 17.6 dB more (8.686 alpha d) plus 1.5 dB for one more pair of "
        "interfaces. Two fixes: (1) model the wall as one surface on its centre plane with "
        "the full thickness, which is what the slab model is made for; (2) keep the solid and "
        "give its material half the thickness, so that the two faces together attenuate like "
        "d (with --unsafe-fixes, --fix does this when every shape using the material is such "
        "a wall; it changes the physics, so plain --fix never does). Neither fix removes what "
        "a solid model adds: its two extra air/material interfaces. Each face still applies "
        "a whole slab's interface losses and reflects on its own, so the half-thickness solid "
        "still loses one more interface pair (|1 - r^2|, 1.5 dB for concrete) than the single "
        "centre surface; only that surface is exactly one wall. The check compares face "
        "planes (normals and offsets), never triangle pairs: parallel, opposite-facing faces "
        "within 25 % of the thickness apart, overlapping by half the larger face and at least "
        "as wide as they are apart. In one shape the two faces must bound material (a slit "
        "between two parts of an outline is two exterior walls); between two shapes both "
        "must be flat sheets (two buildings, or the leaves of a cavity wall, whose faces "
        "happen to be d apart are separate walls). It needs the mesh bodies, so "
        "--no-mesh-data turns it off.",
        '<bsdf type="itu-radio-material" id="concrete">\n'
        '  <string name="type" value="concrete"/>\n'
        '  <float name="thickness" value="0.2"/>\n</bsdf>\n'
        '<shape type="cube" id="mesh-wall">  <!-- a closed box, 0.2 m thick -->\n'
        '  <transform name="to_world"><scale x="0.1" y="2" z="1.5"/></transform>\n'
        '  <ref id="concrete" name="bsdf"/>\n</shape>',
        '<shape type="rectangle" id="mesh-wall">  <!-- fix 1: one surface on the centre plane -->\n'
        '  <transform name="to_world">\n'
        '    <scale x="1.5" y="2"/><rotate y="1" angle="90"/>\n'
        "  </transform>\n"
        '  <ref id="concrete" name="bsdf"/>  <!-- thickness 0.2 -->\n</shape>\n'
        "<!-- fix 2: keep the cube, give each face half the thickness -->\n"
        '<float name="thickness" value="0.1"/>',
        "loads",
        "unsafe",
    ),
    # ---------------------------------------------------------------- SK9 suppressions
    Rule(
        "SK901",
        "unused-suppression",
        W,
        "A suppression comment names a rule that reports nothing where the comment applies.",
        "Stale suppressions hide future problems. --fix removes the unused codes (or the "
        "whole comment).",
        '<!-- scenekit: ignore[SK109] -->\n<float name="thickness" value="0.2"/>',
        '<float name="thickness" value="0.2"/>',
        "n/a",
        "safe",
    ),
    Rule(
        "SK902",
        "invalid-suppression",
        E,
        "A comment starting with 'scenekit:' is not a valid suppression.",
        "Valid forms are ignore[CODES] (the next element, or the element on the same line), "
        "disable[CODES] ... enable[CODES] (a range) and file-ignore[CODES] (the whole file), "
        "with rule codes or names separated by commas and an optional reason after the ']'.",
        "<!-- scenekit: ignore SK109 -->",
        "<!-- scenekit: ignore[SK109] pane is modelled as a sheet -->",
        "n/a",
    ),
    Rule(
        "SK903",
        "unmatched-suppression-range",
        W,
        "A disable[...] has no matching enable[...] (or the other way round).",
        "An open range silently covers the rest of the file, which is rarely meant.",
        "<!-- scenekit: disable[SK116] -->\n...  <!-- no enable -->",
        "<!-- scenekit: disable[SK116] -->\n...\n<!-- scenekit: enable[SK116] -->",
        "n/a",
    ),
]

RULES: dict[str, Rule] = {r.code: r for r in _RULES}
BY_NAME: dict[str, Rule] = {r.name: r for r in _RULES}
assert len(RULES) == len(_RULES) and len(BY_NAME) == len(_RULES), "duplicate rule code or name"


def lookup(code_or_name: str) -> Rule | None:
    """The rule with this code (any case) or kebab name, or ``None``."""
    key = code_or_name.strip()
    return RULES.get(key.upper()) or BY_NAME.get(key.lower())


def all_rules() -> Iterable[Rule]:
    """Every rule, in code order."""
    return sorted(_RULES, key=lambda r: r.code)


def markdown_reference() -> str:
    """The rule reference section of docs/lint.md, generated from this registry."""
    parts = ["| code | name | default | Sionna RT | fix | what |", "|---|---|---|---|---|---|"]
    for r in all_rules():
        parts.append(
            f"| [{r.code}](#{r.anchor}) | {r.name} | {r.severity.value} | {r.sionna} | "
            f"{r.fix if r.fix != 'none' else ''} | {r.summary.replace('|', '/')} |"
        )
    out = ["\n".join(parts), ""]
    family = ""
    for r in all_rules():
        if r.family != family:
            family = r.family
            out.append(f"### {family}xx: {FAMILIES[family]}\n")
        out.append(r.explain().replace("## ", "#### ", 1))
    return "\n".join(out)


DOCS_BEGIN = "<!-- BEGIN RULES: generated from scenekit/lint/registry.py, do not edit by hand -->"
DOCS_END = "<!-- END RULES -->"


def render_docs(text: str) -> str:
    """``text`` (docs/lint.md) with the generated rule reference between the markers."""
    head, sep, rest = text.partition(DOCS_BEGIN)
    _, sep2, tail = rest.partition(DOCS_END)
    if not sep or not sep2:
        raise ValueError("docs/lint.md lacks the BEGIN/END RULES markers")
    return f"{head}{DOCS_BEGIN}\n\n{markdown_reference()}\n{DOCS_END}{tail}"
