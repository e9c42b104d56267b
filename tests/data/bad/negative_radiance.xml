<scene version="3.0.0">
    <shape type="rectangle">
        <emitter type="area"><rgb name="radiance" value="1, -2, 1"/></emitter>
    </shape>
</scene>
