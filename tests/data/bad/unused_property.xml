<scene version="3.0.0">
    <shape type="rectangle">
        <float name="radius" value="2"/>
    </shape>
</scene>
