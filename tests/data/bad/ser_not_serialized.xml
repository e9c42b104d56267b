<scene version="3.0.0">
    <shape type="serialized">
        <string name="filename" value="bad_index.obj"/>
        <integer name="shape_index" value="0"/>
    </shape>
</scene>
