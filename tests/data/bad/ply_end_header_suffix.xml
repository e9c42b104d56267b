<scene version="3.0.0">
    <shape type="ply">
        <string name="filename" value="end_header_suffix.ply"/>
    </shape>
</scene>
