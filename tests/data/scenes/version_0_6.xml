<!-- A Mitsuba 0.6 scene: camelCase property names, which Mitsuba 3 renames to snake_case. -->
<scene version="0.6.0">
    <default name="filmWidth" value="32"/>
    <sensor type="perspective">
        <float name="fov" value="40"/>
        <string name="fovAxis" value="y"/>
        <transform name="toWorld"><lookat origin="0, 0, 4" target="0, 0, 0" up="0, 1, 0"/></transform>
        <sampler type="independent"><integer name="sampleCount" value="7"/></sampler>
        <film type="hdrfilm"><integer name="width" value="$filmWidth"/><integer name="height" value="24"/></film>
    </sensor>
    <shape type="rectangle" id="floor">
        <transform name="toWorld"><scale value="2"/></transform>
        <boolean name="flipNormals" value="true"/>
    </shape>
</scene>
