<scene version="3.0.0">
    <shape type="obj">
        <string name="filename" value="inf_vertex.obj"/>
    </shape>
</scene>
