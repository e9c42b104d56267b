<scene version="3.0.0">
    <shape type="ply">
        <string name="filename" value="no_end_header.ply"/>
    </shape>
</scene>
