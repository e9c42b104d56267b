<scene version="3.0.0">
    <shape type="rectangle">
        <boolean name="flip_normals" value="yes"/>
    </shape>
</scene>
