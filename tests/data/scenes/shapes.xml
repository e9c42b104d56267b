<scene version="3.0.0">
    <shape type="rectangle" id="rect">
        <transform name="to_world"><scale x="2" y="3"/></transform>
    </shape>
    <shape type="cube" id="cube"/>
    <shape type="disk" id="disk"/>
    <shape type="sphere" id="sphere">
        <point name="center" x="1" y="2" z="3"/>
        <float name="radius" value="0.5"/>
    </shape>
    <shape type="rectangle" id="flipped">
        <boolean name="flip_normals" value="true"/>
    </shape>
    <shape type="obj" id="qp">
        <string name="filename" value="assets/quad_pentagon.obj"/>
    </shape>
    <shape type="obj" id="qp_noflip">
        <string name="filename" value="assets/quad_pentagon.obj"/>
        <boolean name="flip_tex_coords" value="false"/>
        <boolean name="face_normals" value="true"/>
    </shape>
    <shape type="obj" id="tri">
        <string name="filename" value="assets/tri_normals.obj"/>
        <transform name="to_world"><rotate x="1" angle="90"/></transform>
    </shape>
    <shape type="ply" id="ply">
        <string name="filename" value="assets/tetra.ply"/>
    </shape>
    <shape type="sphere" id="squashed_sphere">
        <!-- Non-uniform scale: Mitsuba warns and keeps a sphere, of radius |to_world · x| = 3.3874617. -->
        <transform name="to_world">
            <scale x="1" y="1.5" z="0.7"/>
            <rotate x="1" y="1" z="0" angle="50"/>
            <scale x="3" y="1" z="2"/>
            <translate x="1" y="2" z="3"/>
        </transform>
    </shape>
    <shape type="sphere" id="mirrored_sphere">
        <!-- A reflection: Mitsuba 3.9.1 renders this sphere's normals inwards (black from outside). -->
        <transform name="to_world"><scale x="-1" y="1" z="1"/><translate x="5"/></transform>
    </shape>
    <shape type="rectangle" id="mirrored_rectangle">
        <!-- A reflection: Mitsuba's rectangle still faces +z (its normal is to_world's normal of +z). -->
        <transform name="to_world"><scale x="-1" y="1" z="1"/><translate x="-5"/></transform>
    </shape>
    <shape type="cube" id="sheared_cube">
        <!-- A rotation about a non-unit axis: not orthogonal, and Mitsuba keeps its transpose as its
             inverse; Mitsuba 3.9.1's shading normal of the first face is (0.689, -0.477, -0.546). -->
        <transform name="to_world"><rotate x="0.643996747" y="-1.12780936" z="-1.16277701" angle="-129.675853"/></transform>
    </shape>
    <shape type="disk" id="skewed_disk">
        <!-- Mitsuba 3.9.1 hits this disk along x only within 0.2428 of its centre (its stored
             inverse is the transpose), though to_world maps x to 4.118. -->
        <transform name="to_world"><rotate x="1.6" angle="177.219684"/></transform>
    </shape>
    <shape type="cylinder" id="cylinder">
        <point name="p0" value="1, 0, 0"/>
        <point name="p1" value="1, 0, 2"/>
        <float name="radius" value="0.5"/>
        <transform name="to_world"><translate x="0" y="3" z="0"/></transform>
    </shape>
    <shape type="rectangle">
        <emitter type="area"><rgb name="radiance" value="1, 2, 3"/></emitter>
    </shape>
</scene>
