<scene version="3.0.0">
    <!-- assets/*.serialized are written by tests/data/make_serialized.py; Mitsuba 3 reads them
         as the tests expect (positions, uvs as stored, normals, faces). -->
    <shape type="serialized" id="quad4">
        <string name="filename" value="assets/two_meshes_v4.serialized"/>
    </shape>
    <shape type="serialized" id="tetra4">
        <string name="filename" value="assets/two_meshes_v4.serialized"/>
        <integer name="shape_index" value="1"/>
        <transform name="to_world"><translate x="5"/></transform>
    </shape>
    <shape type="serialized" id="quad3">
        <string name="filename" value="assets/two_meshes_v3.serialized"/>
    </shape>
    <shape type="serialized" id="quad3_flat">
        <string name="filename" value="assets/two_meshes_v3.serialized"/>
        <boolean name="face_normals" value="true"/>
    </shape>
</scene>
