"""Naming rules (material_tables/naming_rules.toml + scenekit.materials.rules)."""

from __future__ import annotations

import textwrap
import tomllib
import unicodedata
from pathlib import Path

import pytest

from scenekit.errors import ConfigError
from scenekit.materials.itu import ItuTable, load_itu_table
from scenekit.materials.rules import (
    CATEGORIES,
    NamingRule,
    NamingRules,
    default_rules_path,
    load_naming_rules,
    normalise_name,
)

GHZ = 1e9


@pytest.fixture(scope="module")
def table() -> ItuTable:
    return load_itu_table()


@pytest.fixture(scope="module")
def rules(table: ItuTable) -> NamingRules:
    return load_naming_rules(table=table)


def write(tmp_path: Path, body: str, name: str = "rules.toml") -> Path:
    path = tmp_path / name
    path.write_text(textwrap.dedent(body), encoding="utf-8")
    return path


# -- the default table ------------------------------------------------------------------------

# (name, id of the rule that must match it first)
CASES: list[tuple[str, str]] = [
    # the brief's examples
    ("wall_003", "wall"),
    ("Wall.001", "wall"),
    ("mesh-floor", "floor"),
    ("Glazing_Panel.003", "window"),
    ("Fenster_links", "window"),
    ("窗户2", "window"),
    ("天花板_1", "ceiling"),
    ("Tür_Eingang", "door"),
    ("building_3-itu_marble", "itu-marble"),
    ("building_12-itu_marble", "itu-marble"),
    ("brick_wall_2", "wall-brick"),
    ("ground_floor_wall", "wall"),
    # walls
    ("MainWall", "wall"),
    ("IfcWallStandardCase", "wall"),
    ("windowless_wall", "wall"),
    ("wallpaper", "wall"),
    ("Wand", "wall"),
    ("Außenwand", "wall"),
    ("Aussenwand", "wall"),
    ("Wände", "wall"),
    ("Steinwand", "wall"),
    ("Mauer", "wall"),
    ("Fassade", "wall"),
    ("墙", "wall"),
    ("墙壁_2", "wall"),
    ("混凝土墙", "wall"),
    ("Stahlbetonwand", "wall"),
    ("钢筋混凝土墙", "wall"),
    ("steel_reinforced_concrete_wall", "wall"),
    ("BrickWall", "wall-brick"),
    ("Ziegelwand", "wall-brick"),
    ("Mauerwerk", "wall-brick"),
    ("砖墙", "wall-brick"),
    ("Basic Wall:Exterior - Brick on CMU:123456", "wall-brick"),
    ("curtain_wall", "wall-glass"),
    ("IfcCurtainWall", "wall-glass"),
    ("Glasfassade", "wall-glass"),
    ("玻璃幕墙", "wall-glass"),
    ("indoor_glass_partition", "wall-glass"),
    ("drywall", "wall-plasterboard"),
    ("partition_4", "wall-plasterboard"),
    ("Gipskartonwand", "wall-plasterboard"),
    ("Trennwand", "wall-plasterboard"),
    ("石膏板墙", "wall-plasterboard"),
    ("隔墙", "wall-plasterboard"),
    ("wood_panelling", "wall-wood"),
    ("Holzwand", "wall-wood"),
    ("metal_wall", "wall-metal"),
    ("marble_wall", "wall-marble"),
    # windows
    ("window", "window"),
    ("IfcWindow", "window"),
    ("Schaufenster", "window"),
    ("Dachfenster", "window"),
    ("Fenstertür", "window"),
    ("skylight", "window"),
    ("天窗", "window"),
    ("玻璃窗", "window"),
    ("铝合金窗", "window"),
    ("门窗", "window"),
    ("window_in_brick_wall", "window"),
    ("window_frame", "window-frame"),
    ("Fensterrahmen", "window-frame"),
    ("窗框", "window-frame"),
    ("windowsill", "window-sill"),
    ("Fensterbank", "window-sill"),
    ("窗台", "window-sill"),
    # doors
    ("door", "door"),
    ("FrontDoor", "door"),
    ("maindoor", "door"),
    ("door_frame", "door"),
    ("Tuer_2", "door"),
    ("Haustür", "door"),
    ("Tor_1", "door"),
    ("门", "door"),
    ("木门", "door"),
    ("glass_door", "door-glass"),
    ("Glastür", "door-glass"),
    ("Glasschiebetür", "door-glass"),
    ("玻璃门", "door-glass"),
    ("steel_door", "door-metal"),
    ("Stahltür", "door-metal"),
    ("fire_door", "door-metal"),
    ("garage_door", "door-metal"),
    ("Garagentor", "door-metal"),
    ("gate", "door-metal"),
    ("铁门", "door-metal"),
    ("防火门", "door-metal"),
    # ceilings
    ("ceiling", "ceiling"),
    ("suspended_ceiling", "ceiling"),
    ("Decke", "ceiling"),
    ("Zwischendecke", "ceiling"),
    ("akustische_decke", "ceiling"),
    ("吊顶", "ceiling"),
    ("顶棚", "ceiling"),
    ("Betondecke", "ceiling-concrete"),
    ("Geschossdecke", "ceiling-concrete"),
    ("concrete_ceiling", "ceiling-concrete"),
    ("Holzdecke", "ceiling-wood"),
    ("铝扣板", "ceiling-metal"),
    # roofs
    ("roof", "roof"),
    ("IfcRoof", "roof"),
    ("Flachdach", "roof"),
    ("屋顶", "roof"),
    ("楼顶", "roof"),
    ("Glasdach", "roof-glass"),
    ("玻璃屋顶", "roof-glass"),
    ("Blechdach", "roof-metal"),
    ("metal_roof", "roof-metal"),
    ("彩钢瓦", "roof-metal"),
    ("Dachziegel", "roof-tile"),
    ("roof_tile", "roof-tile"),
    ("瓦", "roof-tile"),
    ("timber_roof", "roof-wood"),
    # floors
    ("floor", "floor"),
    ("Floor_2", "floor"),
    ("Kitchen_Floor", "floor"),
    ("ground_floor", "floor"),
    ("IfcSlab", "floor"),
    ("Boden", "floor"),
    ("Fußboden", "floor"),
    ("Fussboden", "floor"),
    ("Dachboden", "floor"),
    ("Erdgeschoss_Boden", "floor"),
    ("地板", "floor"),
    ("地面", "floor"),
    ("门厅_地面", "floor"),
    ("楼板", "floor"),
    ("wood_floor", "floor-wood"),
    ("WoodenFloor", "floor-wood"),
    ("parquet", "floor-wood"),
    ("Parkett", "floor-wood"),
    ("floorboard", "floor-wood"),
    ("Holzboden", "floor-wood"),
    ("木地板", "floor-wood"),
    ("marble_floor", "floor-marble"),
    ("Marmorboden", "floor-marble"),
    ("大理石地面", "floor-marble"),
    ("carpet", "floor-carpet"),
    ("Teppichboden", "floor-carpet"),
    ("地毯", "floor-carpet"),
    ("vinyl", "floor-vinyl"),
    ("linoleum", "floor-vinyl"),
    ("stairs", "stairs"),
    ("Treppe", "stairs"),
    ("楼梯", "stairs"),
    # furniture and fittings
    ("table", "furniture"),
    ("desk_3", "furniture"),
    ("chair", "furniture"),
    ("armchair", "furniture"),
    ("bookshelf", "furniture"),
    ("cabinet", "furniture"),
    ("cabinet_door", "furniture"),
    ("sofa", "furniture"),
    ("bed", "furniture"),
    ("Möbel", "furniture"),
    ("Tisch", "furniture"),
    ("Schreibtisch", "furniture"),
    ("Esstisch", "furniture"),
    ("Stuhl", "furniture"),
    ("Stühle", "furniture"),
    ("Schrank", "furniture"),
    ("Wandschrank", "furniture"),
    ("Schranktür", "furniture"),
    ("Regal", "furniture"),
    ("Bettdecke", "furniture"),
    ("桌子", "furniture"),
    ("椅子", "furniture"),
    ("衣柜", "furniture"),
    ("墙柜", "furniture"),
    ("家具", "furniture"),
    ("沙发", "furniture"),
    ("glass_table", "furniture-glass"),
    ("Glastisch", "furniture-glass"),
    ("steel_cabinet", "furniture-metal"),
    ("server_rack", "furniture-metal"),
    ("ceiling_light", "lighting"),
    ("Deckenleuchte", "lighting"),
    ("floor_lamp", "lighting"),
    ("路灯", "lighting"),
    ("curtain", "curtain"),
    ("Vorhang", "curtain"),
    ("窗帘", "curtain"),
    ("outdoor_unit", "building-services"),
    ("OutDoorUnit", "building-services"),
    ("radiator", "building-services"),
    ("空调", "building-services"),
    ("Dachrinne", "building-services"),
    ("railing", "railing"),
    ("Geländer", "railing"),
    ("Treppengeländer", "railing"),
    ("栏杆", "railing"),
    # structure
    ("column", "structure"),
    ("concrete_column", "structure"),
    ("Säule", "structure"),
    ("柱", "structure"),
    ("steel_beam", "structure-metal"),
    ("Stahlträger", "structure-metal"),
    # outdoors
    ("indoor_plant", "vegetation"),
    ("InDoorPlant", "vegetation"),
    ("tree", "vegetation"),
    ("street_tree", "vegetation"),
    ("flower_bed", "vegetation"),
    ("Baum", "vegetation"),
    ("Hecke", "vegetation"),
    ("树", "vegetation"),
    ("植物", "vegetation"),
    ("road", "road"),
    ("street", "road"),
    ("pavement", "road"),
    ("asphalt", "road"),
    ("Straße", "road"),
    ("Strasse", "road"),
    ("Fahrbahn", "road"),
    ("路面", "road"),
    ("道路", "road"),
    ("sidewalk", "road-sidewalk"),
    ("Gehweg", "road-sidewalk"),
    ("人行道", "road-sidewalk"),
    ("ground", "ground"),
    ("GroundPlane", "ground"),
    ("terrain", "ground"),
    ("lawn", "ground"),
    ("Gelände", "ground"),
    ("Erdboden", "ground"),
    ("地形", "ground"),
    ("草坪", "ground"),
    ("mud", "ground-wet"),
    ("湿地", "ground-wet"),
    ("sand", "ground-dry"),
    ("Kies", "ground-dry"),
    # a material word alone
    ("brick_3", "brick"),
    ("Ziegel", "brick"),
    ("砖", "brick"),
    ("concrete", "concrete"),
    ("Beton", "concrete"),
    ("Stahlbeton", "concrete"),
    ("混凝土", "concrete"),
    ("水泥", "concrete"),
    ("marble", "marble"),
    ("Marmor", "marble"),
    ("大理石", "marble"),
    ("sandstone", "marble"),
    ("plasterboard", "plasterboard"),
    ("Gipskarton", "plasterboard"),
    ("石膏板", "plasterboard"),
    ("wood", "wood"),
    ("Holz", "wood"),
    ("木", "wood"),
    ("plywood", "plywood"),
    ("Sperrholz", "plywood"),
    ("MDF", "chipboard"),
    ("Spanplatte", "chipboard"),
    ("plexiglass", "acrylic"),
    ("有机玻璃", "acrylic"),
    ("glass", "glass"),
    ("Glas", "glass"),
    ("玻璃", "glass"),
    ("steel", "metal"),
    ("aluminium", "metal"),
    ("Metall", "metal"),
    ("金属", "metal"),
    ("钢", "metal"),
    # the legacy Sionna suffix, one per ITU material (more in test_itu_suffix_rules)
    ("mesh-wall-itu_brick", "itu-brick"),
    ("mat-itu_concrete", "itu-concrete"),
    ("itu_very_dry_ground", "itu-very-dry-ground"),
]

# names no rule may match: look-alikes of role and material words
NO_MATCH: list[str] = [
    "obj_17",
    "Deckel",
    "Wolldecke",
    "floorplan",
    "floor_plan",
    "Türkis",
    "outdoor",
    "Motor",
    "Korridor",
    "gateway",
    "navigate",
    "panel",
    "部门",
    "Leinwand",
    "Gewand",
    "wallet",
    "Wanderweg",
    "vegetable",
    "stable",
    "timetable",
    "tablet",
    "benchmark",
    "bedroom",
    "encounter",
    "statisch",
    "Apotheke",
    "Schranke",
    "clamp",
    "light",
    "product",
    "Beamer",
    "broad",
    "railroad",
    "plane",
    "background",
    "underground",
    "earthquake",
    "thousand",
    "Pferde",
    "Baumarkt",
    "树脂",
    "瓦斯",
    "钢琴",
    "地铁",
    "environment",
    "value",
    "milestone",
    "Glasur",
    "waterproof_membrane",
]


@pytest.mark.parametrize(("name", "rule_id"), CASES)
def test_default_rules_match(rules: NamingRules, name: str, rule_id: str) -> None:
    found = rules.match(name)
    assert found is not None, f"{name!r} ({normalise_name(name)!r}) matched nothing"
    assert found.rule.id == rule_id, f"{name!r} matched {found.rule.id!r} via /{found.pattern}/"
    assert found.pattern in found.rule.patterns


@pytest.mark.parametrize("name", NO_MATCH)
def test_look_alikes_match_nothing(rules: NamingRules, name: str) -> None:
    found = rules.match(name)
    assert found is None, f"{name!r} matched {found.rule.id!r} via /{found.pattern}/"


@pytest.mark.parametrize(
    ("name", "category"),
    [
        ("Glazing_Panel.003", "window"),
        ("indoor_plant", "vegetation"),
        ("outdoor_unit", "metal"),
        ("glass_door", "door"),
        ("Wall.001", "wall"),
        ("brick_3", "other"),
        ("glass", "glass"),
        ("building_3-itu_marble", "other"),  # the stem says nothing more
        ("mesh-wall-itu_brick", "wall"),  # ... and here it does
        ("chair-itu_wood", "furniture"),
        ("itu_wet_ground", "ground"),
        ("concrete_column", "other"),
        ("plexiglass", "glass"),
        ("obj_17", None),
    ],
)
def test_category_of(rules: NamingRules, name: str, category: str | None) -> None:
    assert rules.category_of(name) == category


def test_itu_suffix_rules(rules: NamingRules, table: ItuTable) -> None:
    for material in table.names():
        for name in (f"mesh-thing-itu_{material}", f"itu_{material}.002", f"Mat-ITU_{material}"):
            found = rules.match(name)
            assert found is not None and found.rule.materials == (material,), name
            assert found.rule.category == "other"


def test_every_default_rule_is_reachable_and_tested(rules: NamingRules) -> None:
    from .test_evidence_rules import EVIDENCE_CASES

    tested = {rule_id for _, rule_id in CASES} | {rule_id for _, _, rule_id in EVIDENCE_CASES}
    itu = {r.id for r in rules if r.id.startswith("itu-")}
    assert {r.id for r in rules} - tested - itu == set()


def test_default_file_is_sound(rules: NamingRules, table: ItuTable) -> None:
    data = tomllib.loads(default_rules_path().read_text(encoding="utf-8"))
    assert data["version"] == 1
    assert len(rules) == len(data["rule"])
    ids = [r.id for r in rules]
    assert len(ids) == len(set(ids))
    for rule in rules:
        assert rule.materials, rule.id
        for material in rule.materials:
            assert material in table, f"{rule.id}: {material} is not in the ITU table"
        assert rule.category in CATEGORIES
        assert 0 < rule.thickness_m <= 5
        assert rule.description
        assert rule.source == str(default_rules_path())
        # patterns are matched against normalised (lower-case, NFKC) names
        for pattern in rule.patterns:
            assert pattern == unicodedata.normalize("NFKC", pattern), (rule.id, pattern)
    # every rule but the explicit narrow-band ITU types has a material at Sionna's 3.5 GHz
    narrow = {"itu-clear-acrylic", "itu-floorboard"}
    for rule in rules:
        if rule.id not in narrow:
            assert rule.material_at(3.5 * GHZ, table) is not None, rule.id


# -- normalisation ----------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("raw", "normalised"),
    [
        ("Wall.001", "wall"),
        ("wall_003", "wall"),
        ("mesh-floor", "floor"),
        ("Mesh-Wall.002", "wall"),
        ("mesh_wall", "wall"),
        ("Glazing_Panel.003", "glazing_panel"),
        ("building_12-itu_marble", "building_12_itu_marble"),
        ("obj_17", "obj"),
        ("窗户2", "窗户2"),
        ("天花板_1", "天花板"),
        ("Tür_Eingang", "tür_eingang"),
        (unicodedata.normalize("NFD", "Tür"), "tür"),
        ("\uff37\uff41\uff4c\uff4c", "wall"),  # full-width letters, NFKC
        ("  Brick  Wall (2) ", "brick_wall"),
        ("GlassDoor", "glass_door"),
        ("HVACUnit", "hvac_unit"),
        ("Wall.001.002", "wall"),
        ("001", "001"),
        ("Straße", "straße"),
    ],
)
def test_normalise_name(raw: str, normalised: str) -> None:
    assert normalise_name(raw) == normalised


# -- material at a frequency ------------------------------------------------------------------


@pytest.mark.parametrize(
    ("name", "f_ghz", "material"),
    [
        ("ground", 3.5, "medium_dry_ground"),
        ("ground", 28, "concrete"),  # the ITU grounds are 1-10 GHz only
        ("terrain", 140, "concrete"),
        ("road", 3.5, "asphalt_concrete"),
        ("road", 28, "asphalt_concrete"),
        ("road", 60, "concrete"),  # asphalt is 1-40 GHz
        ("floor", 28, "concrete"),
        ("ceiling", 28, "ceiling_board"),
        ("ceiling", 3.5, "ceiling_board"),
        ("parquet", 3.5, "wood"),  # floorboard is 50-450 GHz
        ("parquet", 60, "floorboard"),
        ("brick_wall", 28, "brick"),
        ("brick_wall", 60, "concrete"),  # brick has no fit 40-110 GHz
        ("carpet", 28, "carpet_tile"),
        ("carpet", 60, "concrete"),
        ("plexiglass", 28, "glass"),
        ("plexiglass", 140, "clear_acrylic"),
        ("window", 28, "glass"),
        ("window_frame", 28, "metal"),
        ("window_frame", 140, "wood"),
        ("steel_door", 28, "metal"),
        ("steel_door", 140, None),  # metal is 1-100 GHz and the rule names nothing else
    ],
)
def test_material_at(
    rules: NamingRules, table: ItuTable, name: str, f_ghz: float, material: str | None
) -> None:
    found = rules.match(name)
    assert found is not None
    assert found.rule.material_at(f_ghz * GHZ, table) == material


# -- user files -------------------------------------------------------------------------------

USER = """\
    version = 1

    [[rule]]
    id = "my-wall"
    patterns = ['(?<![a-z])wall']
    category = "wall"
    materials = ["brick"]
    thickness_m = 0.3
    description = "All our walls are brick."
    """


def test_user_rules_come_first(tmp_path: Path, table: ItuTable) -> None:
    path = write(tmp_path, USER)
    rules = load_naming_rules([path], table=table)
    found = rules.match("Wall.001")
    assert found is not None and found.rule.id == "my-wall"
    assert found.rule.source == str(path)
    assert found.rule.materials == ("brick",) and found.rule.thickness_m == 0.3
    assert rules.rules[0].id == "my-wall"
    # the defaults are still there, after the user rule
    window = rules.match("window")
    assert window is not None and window.rule.id == "window"
    assert len(rules) == len(load_naming_rules(table=table)) + 1


def test_a_user_rule_can_single_out_one_object(tmp_path: Path, table: ItuTable) -> None:
    path = write(
        tmp_path,
        """\
        version = 1

        [[rule]]
        id = "site-cabinet"
        patterns = ['^obj_17$', '^wall_17$']
        category = "furniture"
        materials = ["chipboard"]
        thickness_m = 0.02
        """,
    )
    rules = load_naming_rules([path], table=table)
    for name in ("obj_17", "mesh-obj_17", "OBJ.17", "wall_17", "Wall.17"):
        found = rules.match(name)
        assert found is not None and found.rule.id == "site-cabinet", name
    assert rules.match("obj_18") is None
    other_wall = rules.match("wall_18")
    assert other_wall is not None and other_wall.rule.id == "wall"


def test_user_files_in_the_order_given(tmp_path: Path, table: ItuTable) -> None:
    first = write(tmp_path, USER, "a.toml")
    second = write(tmp_path, USER.replace("my-wall", "their-wall"), "b.toml")
    assert [r.id for r in load_naming_rules([first, second], table=table)][:2] == [
        "my-wall",
        "their-wall",
    ]
    assert [r.id for r in load_naming_rules([second, first], table=table)][:2] == [
        "their-wall",
        "my-wall",
    ]


def test_replace_defaults(tmp_path: Path, table: ItuTable) -> None:
    path = write(tmp_path, USER.replace("version = 1", "version = 1\nreplace_defaults = true"))
    rules = load_naming_rules([path], table=table)
    assert [r.id for r in rules] == ["my-wall"]
    assert rules.match("window") is None
    assert load_naming_rules([path], include_default=False, table=table).rules == rules.rules


def test_include_default_false(tmp_path: Path, table: ItuTable) -> None:
    assert len(load_naming_rules(include_default=False, table=table)) == 0
    rules = load_naming_rules([write(tmp_path, USER)], include_default=False, table=table)
    assert [r.id for r in rules] == ["my-wall"]


def test_same_id_replaces_the_default_in_place(tmp_path: Path, table: ItuTable) -> None:
    defaults = load_naming_rules(table=table)
    index = [r.id for r in defaults].index("ground")
    path = write(
        tmp_path,
        """\
        version = 1

        [[rule]]
        id = "ground"
        patterns = ['(?<![a-z])ground(?![a-z])', 'gelände']
        category = "ground"
        materials = ["wet_ground", "concrete"]
        thickness_m = 2.0
        """,
    )
    rules = load_naming_rules([path], table=table)
    assert len(rules) == len(defaults)
    assert [r.id for r in rules] == [r.id for r in defaults]
    replaced = rules.rules[index]
    assert replaced.source == str(path) and replaced.materials == ("wet_ground", "concrete")
    assert replaced.description == ""
    found = rules.match("ground")
    assert found is not None and found.rule is replaced
    # the replacement keeps the default's place: ground_floor is still a floor
    floor = rules.match("ground_floor")
    assert floor is not None and floor.rule.id == "floor"
    assert rules.get("ground") is replaced
    assert rules.fingerprint() != defaults.fingerprint()


def test_same_id_in_two_user_files(tmp_path: Path, table: ItuTable) -> None:
    a = write(tmp_path, USER, "a.toml")
    b = write(tmp_path, USER, "b.toml")
    with pytest.raises(ConfigError, match="already defined") as info:
        load_naming_rules([a, b], table=table)
    assert info.value.path == b and info.value.line == 3


def test_matches_lists_every_rule_in_order(rules: NamingRules) -> None:
    ids = [m.rule.id for m in rules.matches("brick_wall")]
    assert ids[0] == "wall-brick"
    assert ids.index("wall") < ids.index("brick")


# -- validation -------------------------------------------------------------------------------

RULE = """\
    version = 1

    [[rule]]
    id = "first"
    patterns = ['first']
    category = "other"
    materials = ["concrete"]
    thickness_m = 0.1

    [[rule]]
    id = "{id}"
    patterns = {patterns}
    category = "{category}"
    materials = {materials}
    thickness_m = {thickness}
    {extra}
    """


def bad_file(tmp_path: Path, **fields: str) -> Path:
    values = {
        "id": "second",
        "patterns": "['second']",
        "category": "wall",
        "materials": '["concrete"]',
        "thickness": "0.2",
        "extra": "",
    }
    values.update(fields)
    return write(tmp_path, RULE.format(**values))


@pytest.mark.parametrize(
    ("fields", "message"),
    [
        ({"extra": "colour = 'red'"}, 'unknown key "colour"'),
        ({"extra": "descripton = 'x'"}, 'did you mean "description"?'),
        ({"patterns": "['(?<!wall']"}, "is not a valid regex: missing ), unterminated subpattern"),
        ({"patterns": "['wall', '[a-']"}, "patterns[1] '[a-' is not a valid regex"),
        ({"patterns": "[]"}, "patterns is empty"),
        ({"patterns": "['']"}, "patterns[0] is empty"),
        ({"patterns": "['a*']"}, "matches the empty string"),
        ({"patterns": "'wall'"}, "patterns: Input should be a valid list"),
        ({"category": "flor"}, 'unknown category "flor"; did you mean "floor"?'),
        ({"materials": '["concrte"]'}, 'materials[0]: unknown ITU material "concrte"'),
        ({"materials": '["concrete", "itu_brick"]'}, 'did you mean "brick"?'),
        ({"materials": "[]"}, "materials is empty"),
        ({"materials": '["glass", "glass"]'}, 'materials lists "glass" twice'),
        ({"thickness": "0"}, "thickness_m must be > 0 and <= 5 m, got 0"),
        ({"thickness": "-0.1"}, "thickness_m must be > 0 and <= 5 m"),
        ({"thickness": "5.5"}, "thickness_m must be > 0 and <= 5 m, got 5.5"),
        ({"thickness": "nan"}, "thickness_m: Input should be a finite number"),
        ({"thickness": "'0.2'"}, "thickness_m: Input should be a valid number"),
        ({"id": "first"}, 'duplicate id "first" (also rule #1 in this file)'),
        ({"id": "Wall Brick"}, 'id "Wall Brick" is not a kebab-case id'),
    ],
)
def test_rule_errors(tmp_path: Path, table: ItuTable, fields: dict[str, str], message: str) -> None:
    path = bad_file(tmp_path, **fields)
    with pytest.raises(ConfigError) as info:
        load_naming_rules([path], table=table)
    err = info.value
    assert message in err.one_line()
    assert err.path == path
    assert err.line == 10  # the second [[rule]] header
    assert "rule #2" in err.message
    if fields.get("id") not in ("first", "Wall Brick"):
        assert 'id "second"' in err.message
    assert str(path) in str(err)


def test_missing_key_names_the_rule(tmp_path: Path, table: ItuTable) -> None:
    path = write(
        tmp_path,
        """\
        version = 1
        [[rule]]
        id = "no-materials"
        patterns = ['x']
        category = "other"
        thickness_m = 0.1
        """,
    )
    with pytest.raises(
        ConfigError, match=r'rule #1 \(id "no-materials"\): missing key "materials"'
    ):
        load_naming_rules([path], table=table)


@pytest.mark.parametrize(
    ("body", "message", "line", "column"),
    [
        ("version = 1\n[[rule]\nid = 'x'\n", "malformed TOML", 2, None),
        ("version = 1\nreplace_defaults = yes\n", "malformed TOML: Invalid value", 2, 20),
        ("replace_defaults = true\n", 'missing key "version"', None, None),
        ("version = 2\n", "unsupported naming rules version 2", None, None),
        ("version = 1\nrulez = []\n", 'unknown key "rulez"; did you mean "rule"?', None, None),
        (
            "version = 1\nreplace_defaults = 'yes'\n",
            "replace_defaults: Input should be",
            None,
            None,
        ),
        ("version = 1\nrule = 3\n", "rule: Input should be a valid list", None, None),
    ],
)
def test_file_errors(
    tmp_path: Path,
    table: ItuTable,
    body: str,
    message: str,
    line: int | None,
    column: int | None,
) -> None:
    path = write(tmp_path, body)
    with pytest.raises(ConfigError) as info:
        load_naming_rules([path], table=table)
    assert message in info.value.one_line()
    assert info.value.path == path
    assert info.value.line == line
    if column is not None:
        assert info.value.column == column


@pytest.mark.parametrize(
    ("body", "line", "column"),
    [
        ("version = 1\n\n[[rule]]\nid = 'a'\npatterns = ['x' 'y']\n", 5, 17),
        ("version = 1\n\n[[rule]]\nid = \"a\"\npatterns = ['x'\n", 6, 1),  # at the end
    ],
)
def test_toml_error_has_line_and_column(
    tmp_path: Path, table: ItuTable, body: str, line: int, column: int
) -> None:
    path = write(tmp_path, body)
    with pytest.raises(ConfigError) as info:
        load_naming_rules([path], table=table)
    assert (info.value.line, info.value.column) == (line, column)
    assert info.value.location() == f"{path}:{line}:{column}"
    assert "(at " not in info.value.message


def test_missing_file_and_folder(tmp_path: Path, table: ItuTable) -> None:
    with pytest.raises(ConfigError, match="not found"):
        load_naming_rules([tmp_path / "nope.toml"], table=table)
    with pytest.raises(ConfigError, match="folder"):
        load_naming_rules([tmp_path], table=table)
    bad = tmp_path / "latin1.toml"
    bad.write_bytes("version = 1 # Gel\xe4nde\n".encode("latin-1"))
    with pytest.raises(ConfigError, match="not UTF-8"):
        load_naming_rules([bad], table=table)


def test_loads_without_a_table_argument() -> None:
    assert load_naming_rules().match("wall") is not None


# -- fingerprint ------------------------------------------------------------------------------


def test_fingerprint(tmp_path: Path, table: ItuTable) -> None:
    default = load_naming_rules(table=table)
    assert default.fingerprint() == load_naming_rules(table=table).fingerprint()
    assert len(default.fingerprint()) == 64

    a = load_naming_rules([write(tmp_path, USER, "a.toml")], include_default=False, table=table)
    (tmp_path / "elsewhere").mkdir()
    b_path = write(tmp_path / "elsewhere", "# same rules, another file\n" + USER, "b.toml")
    b = load_naming_rules([b_path], include_default=False, table=table)
    assert a.rules[0].source != b.rules[0].source
    assert a.fingerprint() == b.fingerprint()  # content, not where it came from

    for old, new in [
        ("0.3", "0.31"),
        ('["brick"]', '["brick", "concrete"]'),
        ("'(?<![a-z])wall'", "'(?<![a-z])walls'"),
        ('"wall"', '"other"'),
        ("are brick", "are bricks"),
        ("my-wall", "my-walls"),
    ]:
        changed = write(tmp_path, USER.replace(old, new), "c.toml")
        other = load_naming_rules([changed], include_default=False, table=table)
        assert other.fingerprint() != a.fingerprint(), (old, new)

    # the order is content too
    second = USER.split("\n", 2)[2].replace("my-wall", "your-wall")
    both = load_naming_rules(
        [write(tmp_path, USER + second, "d.toml")], include_default=False, table=table
    )
    assert [r.id for r in both] == ["my-wall", "your-wall"]
    assert NamingRules(tuple(reversed(both.rules))).fingerprint() != both.fingerprint()
    assert NamingRules(both.rules).fingerprint() == both.fingerprint()


def test_naming_rule_is_plain_data(table: ItuTable) -> None:
    rule = NamingRule(
        id="x",
        patterns=("x",),
        category="other",
        materials=("very_dry_ground", "glass"),
        thickness_m=0.1,
        description="",
        source="test",
    )
    assert rule.material_at(5 * GHZ, table) == "very_dry_ground"
    assert rule.material_at(20 * GHZ, table) == "glass"
    assert rule.material_at(500 * GHZ, table) is None
    rules = NamingRules([rule])
    assert rules.match("X_1") is not None and rules.category_of("x") == "other"
