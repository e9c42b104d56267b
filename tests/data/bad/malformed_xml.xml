<scene version="3.0.0">
    <shape type="rectangle">
        <float name="x" value="1">
    </shape>
</scene>
