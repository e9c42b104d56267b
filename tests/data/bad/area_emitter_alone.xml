<scene version="3.0.0">
    <emitter type="area">
        <rgb name="radiance" value="1"/>
    </emitter>
</scene>
