<scene version="3.0.0">
    <sensor type="perspective" id="focal">
        <string name="focal_length" value="35mm"/>
        <film type="hdrfilm">
            <integer name="width" value="64"/>
            <integer name="height" value="48"/>
            <integer name="crop_offset_x" value="8"/>
            <integer name="crop_width" value="16"/>
            <rfilter type="gaussian"><float name="stddev" value="0.25"/></rfilter>
        </film>
    </sensor>
    <sensor type="perspective">
        <float name="fov" value="60"/>
        <string name="fov_axis" value="y"/>
        <float name="near_clip" value="0.5"/>
        <float name="far_clip" value="50"/>
        <float name="principal_point_offset_x" value="0.1"/>
        <transform name="to_world"><lookat origin="0, 0, 4" target="0, 0, 0" up="0, 1, 0"/></transform>
    </sensor>
    <integrator type="path">
        <integer name="max_depth" value="3"/>
        <boolean name="hide_emitters" value="true"/>
    </integrator>
</scene>
