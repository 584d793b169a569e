<scene version="2.1.0">
    <bsdf type="itu-radio-material" id="concrete">
        <string name="type" value="concrete"/>
        <float name="thickness" value="0.2"/>
    </bsdf>
    <bsdf type="itu-radio-material" id="ceiling_board">
        <string name="type" value="ceiling_board"/>
        <float name="thickness" value="0.015"/>
    </bsdf>
    <bsdf type="itu-radio-material" id="glass">
        <string name="type" value="glass"/>
        <float name="thickness" value="0.01"/>
    </bsdf>
    <bsdf type="itu-radio-material" id="plasterboard">
        <string name="type" value="plasterboard"/>
        <float name="thickness" value="0.12"/>
    </bsdf>
    <bsdf type="itu-radio-material" id="wood">
        <string name="type" value="wood"/>
        <float name="thickness" value="0.04"/>
    </bsdf>
    <bsdf type="itu-radio-material" id="wood-20mm">
        <string name="type" value="wood"/>
        <float name="thickness" value="0.02"/>
    </bsdf>
    <shape type="ply" id="mesh-floor_000">
        <string name="filename" value="meshes/floor_000.ply"/>
        <boolean name="face_normals" value="true"/>
        <ref id="concrete" name="bsdf"/>
    </shape>
    <shape type="ply" id="mesh-ceiling_000">
        <string name="filename" value="meshes/ceiling_000.ply"/>
        <boolean name="face_normals" value="true"/>
        <ref id="ceiling_board" name="bsdf"/>
    </shape>
    <shape type="ply" id="mesh-wall_000">
        <string name="filename" value="meshes/wall_000.ply"/>
        <boolean name="face_normals" value="true"/>
        <ref id="concrete" name="bsdf"/>
    </shape>
    <shape type="ply" id="mesh-window_000">
        <string name="filename" value="meshes/window_000.ply"/>
        <boolean name="face_normals" value="true"/>
        <ref id="glass" name="bsdf"/>
    </shape>
    <shape type="ply" id="mesh-wall_001">
        <string name="filename" value="meshes/wall_001.ply"/>
        <boolean name="face_normals" value="true"/>
        <ref id="concrete" name="bsdf"/>
    </shape>
    <shape type="ply" id="mesh-window_001">
        <string name="filename" value="meshes/window_001.ply"/>
        <boolean name="face_normals" value="true"/>
        <ref id="glass" name="bsdf"/>
    </shape>
    <shape type="ply" id="mesh-window_002">
        <string name="filename" value="meshes/window_002.ply"/>
        <boolean name="face_normals" value="true"/>
        <ref id="glass" name="bsdf"/>
    </shape>
    <shape type="ply" id="mesh-window_003">
        <string name="filename" value="meshes/window_003.ply"/>
        <boolean name="face_normals" value="true"/>
        <ref id="glass" name="bsdf"/>
    </shape>
    <shape type="ply" id="mesh-wall_002">
        <string name="filename" value="meshes/wall_002.ply"/>
        <boolean name="face_normals" value="true"/>
        <ref id="concrete" name="bsdf"/>
    </shape>
    <shape type="ply" id="mesh-wall_003">
        <string name="filename" value="meshes/wall_003.ply"/>
        <boolean name="face_normals" value="true"/>
        <ref id="concrete" name="bsdf"/>
    </shape>
    <shape type="ply" id="mesh-wall_004">
        <string name="filename" value="meshes/wall_004.ply"/>
        <boolean name="face_normals" value="true"/>
        <ref id="plasterboard" name="bsdf"/>
    </shape>
    <shape type="ply" id="mesh-door_000">
        <string name="filename" value="meshes/door_000.ply"/>
        <boolean name="face_normals" value="true"/>
        <ref id="wood" name="bsdf"/>
    </shape>
    <shape type="ply" id="mesh-door_001">
        <string name="filename" value="meshes/door_001.ply"/>
        <boolean name="face_normals" value="true"/>
        <ref id="wood" name="bsdf"/>
    </shape>
    <shape type="ply" id="mesh-door_002">
        <string name="filename" value="meshes/door_002.ply"/>
        <boolean name="face_normals" value="true"/>
        <ref id="wood" name="bsdf"/>
    </shape>
    <shape type="ply" id="mesh-wall_005">
        <string name="filename" value="meshes/wall_005.ply"/>
        <boolean name="face_normals" value="true"/>
        <ref id="plasterboard" name="bsdf"/>
    </shape>
    <shape type="ply" id="mesh-wall_006">
        <string name="filename" value="meshes/wall_006.ply"/>
        <boolean name="face_normals" value="true"/>
        <ref id="plasterboard" name="bsdf"/>
    </shape>
    <shape type="ply" id="mesh-furniture_000">
        <string name="filename" value="meshes/furniture_000.ply"/>
        <boolean name="face_normals" value="true"/>
        <ref id="wood-20mm" name="bsdf"/>
    </shape>
    <shape type="ply" id="mesh-furniture_001">
        <string name="filename" value="meshes/furniture_001.ply"/>
        <boolean name="face_normals" value="true"/>
        <ref id="wood-20mm" name="bsdf"/>
    </shape>
    <shape type="ply" id="mesh-furniture_002">
        <string name="filename" value="meshes/furniture_002.ply"/>
        <boolean name="face_normals" value="true"/>
        <ref id="wood-20mm" name="bsdf"/>
    </shape>
    <shape type="ply" id="mesh-furniture_003">
        <string name="filename" value="meshes/furniture_003.ply"/>
        <boolean name="face_normals" value="true"/>
        <ref id="wood-20mm" name="bsdf"/>
    </shape>
    <shape type="ply" id="mesh-furniture_004">
        <string name="filename" value="meshes/furniture_004.ply"/>
        <boolean name="face_normals" value="true"/>
        <ref id="wood-20mm" name="bsdf"/>
    </shape>
    <shape type="ply" id="mesh-furniture_005">
        <string name="filename" value="meshes/furniture_005.ply"/>
        <boolean name="face_normals" value="true"/>
        <ref id="wood-20mm" name="bsdf"/>
    </shape>
</scene>
