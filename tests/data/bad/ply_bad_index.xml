<scene version="3.0.0">
    <shape type="ply">
        <string name="filename" value="bad_index.ply"/>
    </shape>
</scene>
