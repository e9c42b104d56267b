<scene version="3.0.0">
    <shape type="serialized">
        <string name="filename" value="../scenes/assets/two_meshes_v4.serialized"/>
        <integer name="shape_index" value="2"/>
    </shape>
</scene>
