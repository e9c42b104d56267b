<scene version="3.0.0">
    <shape type="serialized">
        <string name="filename" value="nan_vertex.serialized"/>
        <integer name="shape_index" value="0"/>
    </shape>
</scene>
