<scene version="3.0.0">
    <!-- the table gives the mesh offset 2^64 - 3: offset + 4 wraps around -->
    <shape type="serialized">
        <string name="filename" value="offset_wrap.serialized"/>
    </shape>
</scene>
