<scene version="3.0.0">
    <shape type="obj">
        <string name="filename" value="meshes/does_not_exist.obj"/>
    </shape>
</scene>
