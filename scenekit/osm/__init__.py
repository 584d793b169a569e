"""Outdoor scenes from OpenStreetMap: buildings, roads and ground as a named scene dir.

``build_osm_scene(map, bbox, options)`` reads an ``.osm`` / ``.osm.pbf`` file (pyosmium),
projects it to the local East-North-Up frame around the bbox centre, extrudes building
footprints (with courtyards) to prisms, lays roads as ribbons and a ground plane, and
picks ITU materials from tags through the naming rules. ``write_osm_scene`` writes the
scene dir, ``osm_report.json`` and ``footprints.png``; ``compose_scenes`` places an indoor
scene inside. See ``docs/osm.md``.

Modules: ``geo`` (bbox, ENU frame), ``reader`` (pyosmium), ``footprints``, ``buildings``
(heights, roofs, prisms), ``roads``, ``materials``, ``scene`` (composition of all of it),
``plot``, ``compose``, ``deps``. Nothing is imported here, so a missing optional library
(osmium, shapely) is reported by :func:`scenekit.osm.deps.require_osm_deps` as one line.
"""
