<scene version="3.0.0">
    <!-- A Blender + Mitsuba add-on style export: visual bsdfs, only the floor uses the
         Sionna naming shortcut (mat-itu_*); the rest needs naming rules. -->
    <bsdf type="twosided" id="Glass.003">
        <bsdf type="principled">
            <rgb name="base_color" value="0.6 0.8 0.9"/>
        </bsdf>
    </bsdf>
    <bsdf type="twosided" id="Material.001">
        <bsdf type="principled">
            <rgb name="base_color" value="0.8 0.8 0.8"/>
        </bsdf>
    </bsdf>
    <bsdf type="twosided" id="WallPaint">
        <bsdf type="principled">
            <rgb name="base_color" value="0.9 0.88 0.8"/>
        </bsdf>
    </bsdf>
    <bsdf type="twosided" id="Wood_Oak">
        <bsdf type="principled">
            <rgb name="base_color" value="0.55 0.35 0.2"/>
        </bsdf>
    </bsdf>
    <bsdf type="twosided" id="mat-itu_concrete">
        <bsdf type="principled">
            <rgb name="base_color" value="0.5 0.5 0.5"/>
        </bsdf>
    </bsdf>
    <shape type="obj" id="mesh-Floor">
        <string name="filename" value="meshes/Floor.obj"/>
        <ref id="mat-itu_concrete" name="bsdf"/>
    </shape>
    <shape type="obj" id="mesh-Ceiling.001">
        <string name="filename" value="meshes/Ceiling.001.obj"/>
        <ref id="Material.001" name="bsdf"/>
    </shape>
    <shape type="obj" id="mesh-Wand_Nord">
        <string name="filename" value="meshes/Wand_Nord.obj"/>
        <ref id="WallPaint" name="bsdf"/>
    </shape>
    <shape type="obj" id="mesh-Wand_Süd">
        <string name="filename" value="meshes/Wand_Süd.obj"/>
        <ref id="WallPaint" name="bsdf"/>
    </shape>
    <shape type="obj" id="mesh-wall_east">
        <string name="filename" value="meshes/wall_east.obj"/>
        <ref id="WallPaint" name="bsdf"/>
    </shape>
    <shape type="obj" id="mesh-墙_西">
        <string name="filename" value="meshes/墙_西.obj"/>
        <ref id="WallPaint" name="bsdf"/>
    </shape>
    <shape type="obj" id="mesh-Fenster_links">
        <string name="filename" value="meshes/Fenster_links.obj"/>
        <ref id="Glass.003" name="bsdf"/>
    </shape>
    <shape type="obj" id="mesh-Door.002">
        <string name="filename" value="meshes/Door.002.obj"/>
        <ref id="Wood_Oak" name="bsdf"/>
    </shape>
    <shape type="obj" id="mesh-table_1">
        <string name="filename" value="meshes/table_1.obj"/>
        <ref id="Wood_Oak" name="bsdf"/>
    </shape>
    <shape type="obj" id="mesh-obj_17">
        <string name="filename" value="meshes/obj_17.obj"/>
        <ref id="Material.001" name="bsdf"/>
    </shape>
</scene>
