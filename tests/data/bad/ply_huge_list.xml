<scene version="3.0.0">
    <shape type="ply">
        <string name="filename" value="huge_list.ply"/>
    </shape>
</scene>
