<scene version="3.0.0">
    <emitter type="constant"/>
    <emitter type="constant"><rgb name="radiance" value="0.5"/></emitter>
    <shape type="rectangle"/>
</scene>
