#!/usr/bin/env python3
"""Re-measures the README's tables with `sprawl batch`.

Writes a copy of each shipped level (and of the variants the tables use:
the connectors' k, the default level without water, the ablations) into
OUT/levels, grows every one on seeds 1 to 4 for 6000 ticks with
`sprawl batch` (a batch whose summary is already there is kept), and prints
the tables' rows as the README writes them: mean ± standard deviation over
the seeds, then the range.

    python3 tools/readme_tables.py --sprawl target/release/sprawl --out /tmp/tables [--only default,grid]

Tables: overview, streets, k, prim (primary roads), people, grad (density
gradient), abl (ablations), down (downtown), lu (land-use targets, per
seed), lulevels (land uses on every level), lots, dem (Jacksboro),
seeds16, extenders, connected, prefs, levers, bids and spacing (the land
terms over many seeds and at stronger weights, the number of extenders,
the land terms under the connected setting of the spacing table, the
elevation term's preferred height, the trip-circuity levers paired by
seed, the levers of the commercial bid with their ablations, and trip
circuity against the intersection and junction spacings: give them
--seeds 1..16), ablevels
(the land terms' ablations on every level).
"""

import argparse
import csv
import math
import os
import re
import subprocess
import sys

LEVELS = ["default", "grid", "lax", "mixed", "heightmap", "diagonal"]

# Variant name -> (base level, params fields to set, other edits).
VARIANTS = {name: (name, {}, None) for name in LEVELS}
for base in ["default", "mixed", "heightmap", "nowater"]:
    for k in [1, 2, 4]:
        VARIANTS[f"{base}_k{k}"] = ("default" if base == "nowater" else base,
                                    {"connector_k": f"{k}.0"},
                                    "dry" if base == "nowater" else None)
ABLATIONS = {
    "no_water": {"value": "(water: 0.0)"},
    "no_elevation": {"value": "(elevation: 0.0)"},
    "no_cluster": {"value": "(cluster: 0.0, mixing: 0.0)"},
    "no_disparity": {"value": "(disparity: 0.0)"},
    "no_roads": {"value": "(commercial_road_density: 0.0, commercial_road_proximity: 0.0, "
                          "residential_road_density: 0.0, residential_road_proximity: 0.0)"},
    "no_demand": {"value": "(density_demand: 0.0)"},
    "no_primaries": {"primary_builders": "0"},
    "junctions_anywhere": {"primary_junction_spacing": "0.0"},
}
for name, fields in ABLATIONS.items():
    VARIANTS[name] = ("default", fields, None)
# Stronger land terms and the trip-circuity levers (tables "seeds16" and "levers").
for w in ["0.8", "1.6"]:
    VARIANTS[f"water_{w}"] = ("default", {"value": f"(water: {w})"}, None)
for e in ["1.0", "2.0"]:
    VARIANTS[f"elevation_{e}"] = ("default", {"value": f"(elevation: {e})"}, None)
# The elevation term's preferred height (table "prefs", over --seeds 1..16).
PREFS = ["-0.1", "0.0", "0.1", "0.2"]
for p in PREFS:
    VARIANTS[f"elevation_pref_{p}"] = ("default", {"value": f"(elevation_preference: {p})"}, None)
for name, fields in {
    "connectors_16": {"connectors": "16"},
    "connector_radius_20": {"connector_radius": "20"},
    "connector_k_1.2": {"connector_k": "1.2"},
    "primary_spacing_400": {"primary_spacing": "400.0"},
    "slanting": {"slanting_street_bridges": "true"},
}.items():
    VARIANTS[name] = ("default", fields, None)
# The land-term ablations with slanting street bridges on.
for name in ["default", "no_water", "no_elevation", "no_cluster"]:
    base_fields = dict(VARIANTS[name][1])
    base_fields["slanting_street_bridges"] = "true"
    VARIANTS[f"{name}_slanting"] = ("default", base_fields, None)
# Levers of the commercial bid, each with the land-term ablations (table "bids").
BID_LEVERS = [
    ("the defaults", "", {}),
    ("`value.commercial_access` 8 (from 5)", "ca8", {"commercial_access": "8.0"}),
    ("`value.contested_access` 0.25 (from 0.35)", "ct25", {"contested_access": "0.25"}),
    ("`value.rival_bid_slack` 0 (from 0.1)", "rb0", {"rival_bid_slack": "0.0"}),
]
# (ablation variant, the value fields it zeroes, its outcome, expected sign).
LAND_ABLATIONS = [("no_water", "water: 0.0", "value.water_share_50m", -1),
                  ("no_elevation", "elevation: 0.0", "value.height_above_reference_m", -1),
                  ("no_cluster", "cluster: 0.0, mixing: 0.0", "value.same_use_join_share", -1)]
# The number of extenders, with the land-term ablations (table "extenders",
# over --seeds 1..16).
EXTENDERS = ["3", "12", "24"]
for n in EXTENDERS:
    VARIANTS[f"ext_{n}"] = ("default", {"extenders": n}, None)
    for ablation, zeroed, _, _ in LAND_ABLATIONS:
        VARIANTS[f"ext_{n}_{ablation}"] = ("default", {"extenders": n, "value": f"({zeroed})"}, None)
for _, key, value_fields in BID_LEVERS:
    if not key:
        continue
    body = ", ".join(f"{k}: {v}" for k, v in value_fields.items())
    VARIANTS[f"bid_{key}"] = ("default", {"value": f"({body})"}, None)
    for ablation, zeroed, _, _ in LAND_ABLATIONS:
        VARIANTS[f"bid_{key}_{ablation}"] = ("default", {"value": f"({zeroed}, {body})"}, None)
# The intersection spacing, the junction spacing and strong connectors
# (table "spacing", over --seeds 1..16): (label, variant, base level, fields).
STRONG = {"connectors": "24", "connector_radius": "20", "connector_k": "1.5",
          "max_segment_length": "40"}
IS0 = {"min_intersection_spacing": "0"}
JA = {"primary_junction_spacing": "0.0"}
SPACING = [
    ("the level", "default", "default", None),
    ("`min_intersection_spacing` 1", "is1", "default", {"min_intersection_spacing": "1"}),
    ("`min_intersection_spacing` 0", "is0", "default", IS0),
    ("the same, 16 connectors", "is0_c16", "default", {**IS0, "connectors": "16"}),
    ("the same, strong connectors (24, radius 20, k 1.5, segments 40)", "is0_strong", "default",
     {**IS0, **STRONG}),
    ("the same, `max_road_density` 0.45", "is0_strong_rd", "default",
     {**IS0, **STRONG, "max_road_density": "0.45"}),
    ("intersection spacing 0, strong connectors, `primary_junction_spacing` 50", "is0_strong_js50",
     "default", {**IS0, **STRONG, "primary_junction_spacing": "50.0"}),
    ("intersection spacing 0, `primary_junction_spacing` 0", "is0_ja", "default", {**IS0, **JA}),
    ("the same, 16 connectors", "is0_ja_c16", "default", {**IS0, **JA, "connectors": "16"}),
    ("the same, strong connectors", "is0_ja_strong", "default", {**IS0, **JA, **STRONG}),
    ("strong connectors", "strong", "default", STRONG),
    ("strong connectors, `primary_junction_spacing` 0", "strong_ja", "default", {**STRONG, **JA}),
    ("`primary_junction_spacing` 75", "js75", "default", {"primary_junction_spacing": "75.0"}),
    ("`primary_junction_spacing` 50", "js50", "default", {"primary_junction_spacing": "50.0"}),
    ("`primary_junction_spacing` 25", "js25", "default", {"primary_junction_spacing": "25.0"}),
    ("mixed: the level", "mixed", "mixed", None),
    ("mixed: intersection spacing 0, `primary_junction_spacing` 0, 16 connectors", "mixed_is0_ja_c16",
     "mixed", {**IS0, **JA, "connectors": "16"}),
    ("mixed: the same, strong connectors", "mixed_is0_ja_strong", "mixed", {**IS0, **JA, **STRONG}),
    ("lax: the level", "lax", "lax", None),
    ("lax: intersection spacing 0, `primary_junction_spacing` 0, 16 connectors", "lax_is0_ja_c16",
     "lax", {**IS0, **JA, "connectors": "16"}),
    ("lax: the same, strong connectors but its own k of 4", "lax_is0_ja_strong_k4", "lax",
     {**IS0, **JA, **{k: v for k, v in STRONG.items() if k != "connector_k"}}),
]
for _, name, base, fields in SPACING:
    if fields is not None:
        VARIANTS[name] = (base, fields, None)
VARIANTS["jacksboro"] = ("jacksboro", {}, None)
VARIANTS["jacksboro_flat"] = ("jacksboro", {}, "noslope")
# The land-term ablations under the connected setting of table "spacing"
# (intersection spacing 0, junctions anywhere, strong connectors: its
# variant is0_ja_strong; table "connected", over --seeds 1..16).
for ablation, zeroed, _, _ in LAND_ABLATIONS:
    VARIANTS[f"is0_ja_strong_{ablation}"] = ("default", {**IS0, **JA, **STRONG, "value": f"({zeroed})"},
                                             None)


def level_text(root, base, fields, edit):
    """The RON of a variant: the base level with `fields` set in its params."""
    text = open(os.path.join(root, "levels", base + ".ron")).read()
    # Paths in a level are relative to its file: keep them pointing at the repository.
    text = text.replace('"../assets/', '"' + os.path.join(root, "assets") + "/")
    if edit == "dry":
        text = re.sub(r"water_level: [0-9.]+", "water_level: 0.0", text)
        text = re.sub(r"coast: Some\([A-Za-z]+\)", "coast: None", text)
        text = re.sub(r"river: Some\(\([^)]*\)\)", "river: None", text)
    if edit == "noslope":
        text = text.replace("slope: 1.0", "slope: 0.0")
    if not fields:
        return text
    body = ", ".join(f"{k}: {v}" for k, v in fields.items())
    if "params: (" in text:
        for k in fields:
            if re.search(rf"\b{k}:", text.split("params: (", 1)[1]):
                text = re.sub(rf"(params: \((?:.|\n)*?)\b{k}: [^,\n]+,?", r"\1", text, count=1)
        return text.replace("params: (", f"params: ({body}, ", 1)
    i = text.rstrip().rfind(")")
    return text[:i].rstrip().rstrip(",") + f",\n    params: ({body}),\n)\n"


def grow(sprawl, root, out, name, seeds, ticks, jobs):
    base, fields, edit = VARIANTS[name]
    os.makedirs(os.path.join(out, "levels"), exist_ok=True)
    path = os.path.join(out, "levels", name + ".ron")
    with open(path, "w") as f:
        f.write(level_text(root, base, fields, edit))
    dest = os.path.join(out, name)
    if os.path.exists(os.path.join(dest, "summary.csv")):
        return dest
    subprocess.run([sprawl, "batch", "--level", path, "--seeds", seeds, "--ticks", str(ticks),
                    "--out", dest, "--jobs", str(jobs)], check=True,
                   stdout=subprocess.DEVNULL)
    return dest


def rows(dest):
    with open(os.path.join(dest, "summary.csv")) as f:
        return [r for r in csv.DictReader(f) if r["seed"].isdigit()]


def values(dest, column):
    return [float(r[column]) for r in rows(dest) if r[column] not in ("", "NaN")]


def mean(v):
    return sum(v) / len(v)


def sd(v):
    m = mean(v)
    return math.sqrt(sum((x - m) ** 2 for x in v) / (len(v) - 1)) if len(v) > 1 else 0.0


def num(x, digits):
    """`x` with `digits` decimals; thousands split by a space."""
    s = f"{x:,.{digits}f}"
    return s.replace(",", " ")


def stat(v, digits):
    return f"{mean_sd(v, digits)} ({num(min(v), digits)} to {num(max(v), digits)})"


STREETS = [
    ("streets.dead_end_share", 3), ("streets.streets_per_node_mean", 2),
    ("streets.junction_3way_share", 2), ("streets.junction_4way_share", 2),
    ("streets.edge_circuity", 3), ("streets.trip_circuity", 2),
    ("streets.junctions_per_km2", 0), ("streets.mean_edge_length_m", 0),
    ("blocks.median_area_m2", 0), ("blocks.face_median_area_m2", 0),
    ("density.centre_to_edge", 2),
]
PRIMARIES = [
    ("streets.largest_network_share", 3), ("streets.trip_circuity", 2),
    ("primaries.patch_share", 3), ("primaries.length_share", 3),
    ("primaries.built_within_spacing_share", 3), ("primaries.farthest_built_m", 0),
    ("primaries.routes", 1), ("primaries.steep_stations", 1),
    ("primaries.failed_routes", 2), ("primaries.seed_networks", 2),
]
ABLATION_ROWS = [
    ("water", "no_water", "value.water_share_50m", 3, -1),
    ("elevation", "no_elevation", "value.height_above_reference_m", 2, -1),
    ("cluster (and mixing)", "no_cluster", "value.same_use_join_share", 3, -1),
    ("disparity", "no_disparity", "value.disparity_mean", 3, 1),
    ("road density and proximity (4 weights)", "no_roads", "value.road_distance_ratio", 3, 1),
    ("road density and proximity (4 weights)", "no_roads", "value.road_density_ratio", 3, -1),
    ("density demand", "no_demand", "density.centre_to_edge", 2, -1),
    ("primaries off: trip circuity", "no_primaries", "streets.trip_circuity", 3, 1),
    ("junctions anywhere: trip circuity", "junctions_anywhere", "streets.trip_circuity", 3, -1),
]


def ablation(a, b, sign):
    """Per-seed moves from `a` (term on) to `b` (zeroed), twice the larger
    standard deviation, and how many seeds moved by `sign` at all and
    beyond that."""
    moved = [y - x for x, y in zip(a, b)]
    limit = 2 * max(sd(a), sd(b))
    right = sum(1 for m in moved if m * sign > 0)
    beyond = sum(1 for m in moved if m * sign > limit)
    return moved, limit, right, beyond


def windows(a, b, sign):
    """Runs of 4 seeds (1 to 4, 5 to 8, ...) on each of which the outcome
    moved by `sign` beyond those four seeds' own 2 sd."""
    return sum(1 for k in range(0, len(a) - 3, 4) if ablation(a[k:k + 4], b[k:k + 4], sign)[3] == 4)


def mean_sd(v, digits):
    return f"{num(mean(v), digits)} ± {num(sd(v), digits)}"


def per_seed(v, digits):
    return ", ".join(num(x, digits) for x in v)


OVERVIEW = [("road_patches", 0), ("residential_buildings", 0), ("commercial_buildings", 0),
            ("industrial_buildings", 0), ("residential_population", 0),
            ("commercial_population", 0), ("mean_value", 2)]
PEOPLE = [("people.residents", 0), ("people.jobs", 0), ("people.residents_per_ha", 0),
          ("people.jobs_per_ha", 0), ("people.people_per_ha", 0)]
GRADIENT = [("density.r_m", 0), ("density.centre_to_edge", 2),
            ("density.commercial_centre_to_edge", 2), ("density.clark.gradient_per_km", 3),
            ("density.clark.r2", 3)]
LAND_USES = [("land_uses.industry_share", 3), ("land_uses.industry_slope_percent", 1),
             ("land_uses.housing_slope_percent", 1), ("land_uses.residential_near_industry", 3),
             ("land_uses.residential_near_housing", 3), ("land_uses.park_share", 3),
             ("land_uses.park_median_ha", 2), ("land_uses.residents_near_park", 3),
             ("land_uses.schools", 1), ("land_uses.residents_near_school", 3),
             ("land_uses.cemeteries", 1), ("land_uses.cemetery_distance_m", 0),
             ("land_uses.home_median_distance_m", 0)]
LU_TARGETS = [
    ("industry's mean grade (%)", "land_uses.industry_slope_percent", 1),
    ("housing's mean grade (%)", "land_uses.housing_slope_percent", 1),
    ("residential share of the land within 100 m of industry", "land_uses.residential_near_industry", 3),
    ("residential share of the land within 100 m of homes", "land_uses.residential_near_housing", 3),
    ("industry's share of the urban footprint", "land_uses.industry_share", 3),
    ("parks' share of the urban footprint", "land_uses.park_share", 3),
    ("median park (ha)", "land_uses.park_median_ha", 1),
    ("residents within 400 m of a park", "land_uses.residents_near_park", 3),
    ("schools", "land_uses.schools", 0),
    ("residents within 800 m of a school", "land_uses.residents_near_school", 3),
    ("cemeteries", "land_uses.cemeteries", 0),
    ("cemetery land's mean distance from the centre (m)", "land_uses.cemetery_distance_m", 0),
    ("the median home's distance from the centre (m)", "land_uses.home_median_distance_m", 0),
    ("density within 0.2 R / beyond 0.8 R", "density.centre_to_edge", 2),
    ("commercial share within 0.2 R / beyond 0.8 R", "density.commercial_centre_to_edge", 2),
]
LOTS = [("lots.count", 0), ("lots.vacant", 0), ("lots.frontage_share", 3),
        ("lots.residential.median_area_m2", 0), ("lots.commercial.median_area_m2", 0),
        ("lots.industrial.median_area_m2", 0), ("lots.residential.median_frontage_m", 0),
        ("lots.commercial.median_frontage_m", 0), ("lots.industrial.median_frontage_m", 0),
        ("lots.residential.median_aspect", 1), ("lots.commercial.median_aspect", 1),
        ("lots.industrial.median_aspect", 1), ("blocks.face_median_area_m2", 0),
        ("blocks.faces_without_land", 0), ("blocks.median_area_m2", 0),
        ("lots.footprints.residential_median_m2", 0), ("lots.footprints.commercial_median_m2", 0),
        ("lots.footprints.industrial_median_m2", 0), ("lots.footprints.dropped", 0),
        ("lots.age.median_ticks", 0), ("lots.age.rebuilt", 0), ("lots.age.demolished", 0)]
DEM = [("terrain.built_slope_percent", 1), ("terrain.reach_slope_percent", 1),
       ("terrain.slope_ratio", 2), ("terrain.built_valley_share", 2),
       ("terrain.reach_valley_share", 2), ("terrain.built_near_water_share", 2),
       ("terrain.reach_near_water_share", 2), ("people.residents", 0),
       ("streets.built_footprint_km2", 2)]


def table_row(label, dest, columns, cell=stat):
    """A table row: `label`, then `cell` of each column's figures over the seeds."""
    return "| " + label + " | " + " | ".join(cell(values(dest, c), d) for c, d in columns) + " |"


# Tables with a row per shipped level: (name, title, columns, cell).
PER_LEVEL = [
    ("overview", "overview (mean ± sd)", OVERVIEW, mean_sd),
    ("streets", "streets", STREETS, stat),
    ("prim", "primaries", PRIMARIES, stat),
    ("people", "people (mean ± sd)", PEOPLE, mean_sd),
    ("grad", "gradient (mean ± sd)", GRADIENT, mean_sd),
    ("lulevels", "land uses, every level", LAND_USES, stat),
]
# (term, weight on, variant on, variant zeroed, outcome, digits, expected sign).
SEEDS16 = [
    ("water", "0.4 (default)", "default", "no_water", "value.water_share_50m", 3, -1),
    ("water", "0.8", "water_0.8", "no_water", "value.water_share_50m", 3, -1),
    ("water", "1.6", "water_1.6", "no_water", "value.water_share_50m", 3, -1),
    ("elevation", "0.5 (default)", "default", "no_elevation", "value.height_above_reference_m", 2, -1),
    ("elevation", "1.0", "elevation_1.0", "no_elevation", "value.height_above_reference_m", 2, -1),
    ("elevation", "2.0", "elevation_2.0", "no_elevation", "value.height_above_reference_m", 2, -1),
    ("cluster and mixing", "1 and 0.4 (default)", "default", "no_cluster", "value.same_use_join_share", 3, -1),
    ("water, slanting street bridges", "0.4", "default_slanting", "no_water_slanting", "value.water_share_50m", 3, -1),
    ("elevation, slanting street bridges", "0.5", "default_slanting", "no_elevation_slanting", "value.height_above_reference_m", 2, -1),
    ("cluster, slanting street bridges", "1 and 0.4", "default_slanting", "no_cluster_slanting", "value.same_use_join_share", 3, -1),
]
LEVERS = [
    ("none (the level)", "default"),
    ("`primary_junction_spacing` 0", "junctions_anywhere"),
    ("`connectors` 16", "connectors_16"),
    ("`connector_radius` 20", "connector_radius_20"),
    ("`connector_k` 1.2", "connector_k_1.2"),
    ("`primary_spacing` 400 m", "primary_spacing_400"),
    ("`slanting_street_bridges` on", "slanting"),
]
DOWNTOWN = [("density.centre_to_edge", 2), ("density.commercial_centre_to_edge", 2),
            ("density.commercial_share_centre", 2), ("density.commercial_share_edge", 2),
            ("density.clark.gradient_per_km", 2), ("density.clark.r2", 2)]


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sprawl", required=True)
    ap.add_argument("--out", required=True)
    ap.add_argument("--seeds", default="1..4")
    ap.add_argument("--ticks", type=int, default=6000)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--tables", default="streets,k,prim,abl,down")
    ap.add_argument("--try", dest="trials", action="append", default=[],
                    metavar="NAME=LEVEL:FIELD=VALUE;...",
                    help="also grow LEVEL with params FIELD set (a trial), and print its rows")
    args = ap.parse_args()
    for t in args.trials:
        name, spec = t.split("=", 1)
        base, _, fields = spec.partition(":")
        VARIANTS[name] = (base, dict(f.split("=", 1) for f in fields.split(";") if f), None)
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    tables = args.tables.split(",")
    g = lambda n: grow(args.sprawl, root, args.out, n, args.seeds, args.ticks, args.jobs)

    def per_level(name):
        for key, title, columns, cell in PER_LEVEL:
            if key == name and key in tables:
                print(f"## {title}")
                for n in LEVELS:
                    print(table_row(n, g(n), columns, cell))

    per_level("overview")
    per_level("streets")
    if "k" in tables:
        print("## k")
        for base, label in [("default", "default"), ("mixed", "mixed"), ("heightmap", "heightmap"),
                            ("nowater", "default without water")]:
            for k in [1, 2, 4]:
                print(table_row(f"{label}, k = {k}", g(f"{base}_k{k}"), STREETS))
    per_level("prim")
    if "abl" in tables:
        print("## ablations (moved = zeroed - default, per seed)")
        on = g("default")
        for label, variant, col, d, sign in ABLATION_ROWS:
            a, b = values(on, col), values(g(variant), col)
            moved, limit, right, beyond = ablation(a, b, sign)
            print(f"| {label} | {col} | {mean_sd(a, d)} | {mean_sd(b, d)} | "
                  + ", ".join(f"{m:+.{d}f}" for m in moved)
                  + f" | {num(limit, d)} | direction {right}/{len(moved)}, "
                  f"beyond 2 sd {beyond}/{len(moved)} |")
    per_level("people")
    per_level("grad")
    if "lu" in tables:
        print("## land-use targets, default (per seed | mean ± sd)")
        on = g("default")
        for label, c, d in LU_TARGETS:
            v = values(on, c)
            print(f"| {label} | {per_seed(v, d)} | {mean_sd(v, d)} |")
    per_level("lulevels")
    if "lots" in tables:
        print("## lots, default (per seed; range)")
        on = g("default")
        for c, d in LOTS:
            v = values(on, c)
            print(f"| {c} | {per_seed(v, d)} | {num(min(v), d)} to {num(max(v), d)} |")
    if "dem" in tables:
        print("## jacksboro: the level, then value.slope 0")
        for n in ["jacksboro", "jacksboro_flat"]:
            print(table_row(n, g(n), DEM))
    for t in args.trials:
        name = t.split("=", 1)[0]
        print(f"## trial {name}")
        print(table_row(name, g(name), STREETS))
        print(table_row(name, g(name), PRIMARIES))
    if "seeds16" in tables:
        print("## land terms over the seeds, and at stronger weights (windows: runs of 4 seeds "
              "holding every seed beyond their own 2 sd)")
        for term, weight, v_on, v_off, col, d, sign in SEEDS16:
            a, b = values(g(v_on), col), values(g(v_off), col)
            moved, limit, right, beyond = ablation(a, b, sign)
            held = windows(a, b, sign)
            dens = values(g(v_on), "density.centre_to_edge")
            res = values(g(v_on), "people.residents")
            print(f"| {term}, {weight} | {col} | {mean_sd(a, d)} | {mean_sd(b, d)} | "
                  f"{mean(moved):+.{d}f} | {right} of {len(moved)} | {beyond} | {held} | "
                  f"{sum(1 for x in dens if x < 3)} | {num(mean(res), 0)} |")
    def land_cells(on):
        cells = []
        for abl, _, col, sign in LAND_ABLATIONS:
            off = abl if on == "default" else f"{on}_{abl}"
            a, b = values(g(on), col), values(g(off), col)
            moved, limit, right, beyond = ablation(a, b, sign)
            held = windows(a, b, sign)
            d = 2 if col.startswith("value.height") else 3
            cells.append(f"{mean(moved):+.{d}f}; {right}, {beyond}, {held}")
        dens = values(g(on), "density.centre_to_edge")
        comm = values(g(on), "density.commercial_centre_to_edge")
        return cells + [str(sum(1 for x in dens if x < 3)), str(sum(1 for x in comm if x < 2)),
                        num(mean(values(g(on), "people.residents")), 0),
                        num(mean(values(g(on), "streets.trip_circuity")), 3)]
    if "connected" in tables:
        print("## the land terms under the connected setting (cells as in extenders)")
        for label, on in [("the level", "default"), ("connected", "is0_ja_strong")]:
            print(f"| {label} | " + " | ".join(land_cells(on)) + " |")
    if "extenders" in tables:
        print("## the number of extenders (per term: mean move, seeds the right way, beyond 2 sd, "
              "windows of 4 seeds holding every seed)")
        for n in ["6 (default)"] + EXTENDERS:
            on = "default" if n.startswith("6") else f"ext_{n}"
            print(f"| {n} | " + " | ".join(land_cells(on)) + " |")
    if "prefs" in tables:
        print("## the elevation term's preferred height (windows as in seeds16)")
        pref_rows = [("0.05 (default)", "default")] + [(p, f"elevation_pref_{p}") for p in PREFS]
        b = values(g("no_elevation"), "value.height_above_reference_m")
        for p, v in pref_rows:
            a = values(g(v), "value.height_above_reference_m")
            moved, limit, right, beyond = ablation(a, b, -1)
            held = windows(a, b, -1)
            dens = values(g(v), "density.centre_to_edge")
            comm = values(g(v), "density.commercial_centre_to_edge")
            res = values(g(v), "people.residents")
            print(f"| {p} | {mean_sd(a, 2)} | {mean(moved):+.2f} | {right} of {len(moved)} | "
                  f"{beyond} ({num(limit, 2)}) | {held} | {', '.join(f'{m:+.2f}' for m in moved[:4])} | "
                  f"{sum(1 for x in dens if x < 3)} | {sum(1 for x in comm if x < 2)} | {num(mean(res), 0)} |")
    if "levers" in tables:
        print("## trip circuity levers (paired change, mean ± standard error)")
        base = values(g("default"), "streets.trip_circuity")
        for label, v in LEVERS:
            t = values(g(v), "streets.trip_circuity")
            diff = [x - y for x, y in zip(t, base)]
            change = "" if v == "default" else f"{mean(diff):+.3f} ± {sd(diff) / math.sqrt(len(diff)):.3f}"
            spn = values(g(v), "streets.streets_per_node_mean")
            res = values(g(v), "people.residents")
            print(f"| {label} | {stat(t, 3)} | {change} | {num(mean(spn), 2)} | {num(mean(res), 0)} |")
    if "bids" in tables:
        print("## levers of the commercial bid (beyond 2 sd over the seeds; in brackets, "
              "of the first 4 seeds beyond those four's 2 sd)")
        for label, key, _ in BID_LEVERS:
            on = g("default" if not key else f"bid_{key}")
            comm = values(on, "density.commercial_centre_to_edge")
            first = [str(i + 1) for i, c in enumerate(comm[:4]) if c < 2]
            cells = [f"{sum(1 for c in comm if c < 2)} (of seeds 1 to 4: {', '.join(first) or 'none'})",
                     str(sum(1 for x in values(on, "density.centre_to_edge") if x < 3)),
                     num(mean(values(on, "people.residents")), 0)]
            for variant, _, col, sign in LAND_ABLATIONS:
                off = g(variant if not key else f"bid_{key}_{variant}")
                a, b = values(on, col), values(off, col)
                cells.append(f"{ablation(a, b, sign)[3]} ({ablation(a[:4], b[:4], sign)[3]})")
            print(f"| {label} | " + " | ".join(cells) + " |")
    if "spacing" in tables:
        print("## trip circuity against the intersection and junction spacings (paired with "
              "the level; in brackets, seeds 1 to 4)")
        for label, v, base, _ in SPACING:
            t = values(g(v), "streets.trip_circuity")
            ref = values(g(base), "streets.trip_circuity")
            diff = [x - y for x, y in zip(t, ref)]
            change = "" if v == base else f"{mean(diff):+.3f} ± {sd(diff) / math.sqrt(len(diff)):.3f}"
            comm = values(g(v), "density.commercial_centre_to_edge")
            print(f"| {label} | {mean(t):.3f} ({mean(t[:4]):.3f}) | {change} | "
                  f"{sum(1 for x in t if x <= 1.35)} | "
                  f"{mean(values(g(v), 'primaries.patch_share')):.3f} | "
                  f"{num(mean(values(g(v), 'people.residents')), 0)} | "
                  f"{mean(comm):.2f}; {sum(1 for c in comm if c < 2)} | "
                  f"{sum(1 for x in values(g(v), 'density.centre_to_edge') if x < 3)} |")
    if "ablevels" in tables:
        print("## the land terms' ablations on every level (seeds moved the right way, "
              "beyond 2 sd; downtowns holding)")
        for n in LEVELS:
            on = g(n)
            cells = []
            for ablation_name, zeroed, col, sign in LAND_ABLATIONS:
                name = f"{n}_{ablation_name}"
                VARIANTS.setdefault(name, (n, {"value": f"({zeroed})"}, None))
                _, _, right, beyond = ablation(values(on, col), values(g(name), col), sign)
                cells.append(f"{right}, {beyond}")
            cells.append(str(sum(1 for c in values(on, "density.commercial_centre_to_edge") if c >= 2)))
            cells.append(str(sum(1 for c in values(on, "density.centre_to_edge") if c >= 3)))
            print(f"| {n} | " + " | ".join(cells) + " |")
    if "down" in tables:
        print("## downtown (default)")
        on = g("default")
        for col, d in DOWNTOWN:
            v = values(on, col)
            print(f"| {col} | {per_seed(v, d)} | {mean_sd(v, d)} |")

if __name__ == "__main__":
    sys.exit(main())
